// Small helpers shared by the test files: paths, temporary folders, running the CLI.
#pragma once
#include <string>

namespace phongref::test {

std::string source_dir();               // the repository root
std::string cli_path();                 // the built phongref executable
std::string make_temp_dir(const std::string& tag);  // a fresh folder under the system temp dir
void write_text(const std::string& path, const std::string& text);
std::string read_text(const std::string& path);

struct CommandResult {
    int exit_code = -1;
    std::string output;  // stdout and stderr together
};
// Runs a shell command line and captures what it prints.
CommandResult run(const std::string& command_line);

}  // namespace phongref::test
