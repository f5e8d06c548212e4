// Checks every subcommand makes on its command line before any work: numeric options are
// finite and in range, and no output reaches one of the command's inputs.
// Not for: checking file contents (the loaders) or writing files (base/text_file.h).
#pragma once
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace phongref::cli {

// A CLI11 check for a number in [lo, hi]: the whole text must be a decimal number, and NaN and
// the infinities are refused (CLI::Range lets NaN through, since every comparison with it is
// false). The message names the range in shortest decimals: "must be a number in [0, 1e+30],
// not nan".
CLI::Validator number_in(double lo, double hi);

// A file of a command line and what the command calls it: an output ("-o", "--diff",
// "--out's crossval.json") or an input ("the scene file", "input A").
struct NamedFile {
    std::string what, path;
};

// Whether no output names the same file as an input: the same st_dev and st_ino after
// following symlinks, so the same path spelled differently, a hard link and a symlink to an
// input all count. A path that does not exist yet cannot be an input. On a match, prints one
// line ("render: -o s.png names the scene file itself (s.png); refusing to overwrite an input")
// and returns false; the command then exits kUsage with nothing written.
bool outputs_spare_inputs(const std::string& command, const std::vector<NamedFile>& outputs,
                          const std::vector<NamedFile>& inputs);

// The files a scene path reads that the command line names or implies: the file itself and,
// for an OBJ scene, its sidecar (--scene, else <stem>.scene.json beside it).
std::vector<NamedFile> scene_inputs(const std::string& scene_path, const std::string& what = "the scene file");

// The first of paths that is or lies inside one of folders (ancestors compared by st_dev and
// st_ino, so symlinked spellings count too), as its index and that folder, or nullopt. A path
// that does not exist yet is judged by its existing ancestors; folders that do not exist hold
// nothing. Linear in the folders plus the paths' depths, so that a run of many scenes checks
// each against every scene folder cheaply.
std::optional<std::pair<size_t, std::string>> path_in_folders(const std::vector<std::string>& paths,
                                                              const std::vector<std::string>& folders);

}  // namespace phongref::cli
