// Hostile input, the command line's side: every numeric option of every command refuses NaN, the
// infinities and values out of its range; no command writes over one of its inputs
// (item 5); image reads take regular files only, bounded (item 8). Each refusal is one line on
// stderr and an exit code, with nothing written.
// Not for: the loaders' own refusals (faults_load_test.cpp) or output faults (faults_output_test.cpp).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;


// A run of phongref with its stderr apart; `timeout 60` turns a hang into exit 124, so a
// regression fails the test instead of stopping the suite (every run here takes well under 1 s).
struct CliRun {
    int exit_code = -1;
    std::string out, err;
};
CliRun phongref(const std::string& args) {
    const std::string err_file = test::make_temp_dir("faults_cli_err") + "/stderr";
    // GLIBC_TUNABLES set: phongref does not re-run itself for huge pages (src/cli/main.cpp), which
    // halves the processes of the ~300 runs here and changes nothing they check.
    const auto r = test::run("{ GLIBC_TUNABLES=glibc.malloc.hugetlb=0 timeout 60 " + test::quoted(test::cli_path()) + " " + args + " 2>" +
                             test::quoted(err_file) + "; }");
    return {r.exit_code, r.output, test::read_text(err_file)};
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// One line on stderr, starting "phongref: ", and the exit code.
void expect_one_line(const CliRun& r, int exit_code, const std::string& what) {
    EXPECT_EQ(r.exit_code, exit_code) << what << "\nstderr: " << r.err << "stdout: " << r.out;
    EXPECT_EQ(lines(r.err), 1u) << what << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("phongref: ", 0), 0u) << what << "\n" << r.err;
}

// ---- item 15: numeric options ----

// One numeric option of one command. `base` completes the command line so that, were the value
// accepted, the run would stop at once with exit 3 (an input that does not exist), never
// render; `good` is a value in range, which must not be a usage error; `bad` are the values
// just outside the range, beyond the ones every option refuses (kAlwaysBad).
struct NumericOption {
    std::string command, option, base, good;
    std::vector<std::string> bad;
};

// Refused by every numeric option: none of them takes a negative number, a NaN or an infinity
// (as strtod spells them), a number past double's range or a word; 1e300 is past every
// option's largest.
const std::vector<std::string> kAlwaysBad = {"nan", "-nan", "inf", "-Infinity", "-1", "1e300", "1e999", "x"};

std::vector<NumericOption> numeric_options(const std::string& dir) {
    const std::string missing = test::quoted(dir + "/missing.json");
    const std::string render = missing + " -o " + test::quoted(dir + "/o.png");
    const std::string compare = test::quoted(dir + "/missing-a.png") + " " + test::quoted(dir + "/missing-b.png");
    const std::string crossval = missing + " --with povray";
    const std::string grade = test::quoted(dir + "/missing.toml") + " " + test::quoted(dir) + " --out " + test::quoted(dir + "/grade");
    const std::string study = missing + " --out " + test::quoted(dir + "/study");
    return {
        {"render", "--aa", render, "4", {"0", "17", "1.5"}},
        {"render", "--threads", render, "2", {"257"}},
        {"render", "--shininess-factor", render + " --mistake shininess-scaled", "2", {"1e13"}},
        {"compare", "--fail", compare, "0.01", {"1e31"}},
        {"compare", "--failpercent", compare, "5", {"100.5"}},
        {"compare", "--hardfail", compare, "0.5", {"1e31"}},
        {"compare", "--warn", compare, "0.01", {"1e31"}},
        {"compare", "--warnpercent", compare, "5", {"101"}},
        {"compare", "--hardwarn", compare, "0.5", {"1e31"}},
        {"compare", "--diff-scale", compare, "10", {"0", "1e-7", "1e10"}},
        // --random with a value in range would render: its good value is not run.
        {"crossval", "--random", crossval, "", {"0", "10001", "2.5"}},
        {"crossval", "--samples", crossval, "16", {"0", "4097"}},
        {"crossval", "--threads", crossval, "2", {"257"}},
        {"crossval", "--timeout", crossval, "30", {"0", "1e-4", "86401"}},
        {"crossval", "--seed", crossval, "7", {"1.5", "18446744073709551616", "1e3"}},
        {"crossval", "--shard", crossval, "1/2", {"0/2", "3/2", "nan/2", "1/inf", "-1/2", "1/99999999999999999999"}},
        {"grade", "--threads", grade, "2", {"257"}},
        {"grade", "--shard", grade, "1/2", {"0/2", "3/2", "nan/2", "1/inf", "-1/2", "1/99999999999999999999"}},
        {"study", "--segments", study, "8,16", {"2", "4097", "8,nan"}},
        {"study", "--aa", study, "1,2", {"0", "65", "1,inf"}},
        {"study", "--samples", study, "4", {"0", "4097"}},
        {"study", "--cycles-segments", study, "16", {"2", "4097"}},
        {"study", "--povray-method1", study, "1,2", {"0", "10"}},
        {"study", "--povray-method2", study, "1,2", {"0", "10"}},
        {"study", "--reference-aa", study, "8", {"1", "65"}},
        {"study", "--repeats", study, "2", {"0", "101"}},
        {"study", "--threads", study, "2", {"257"}},
        {"study", "--timeout", study, "60", {"0", "1e-4", "86401"}},
        {"study", "--max-memory", study, "2", {"0", "1e-4", "1e7"}},
    };
}

// The options taking numbers as text (I/N, a 64-bit seed): their help says TEXT, so the
// completeness check below cannot find them by type.
const std::set<std::string> kNumbersAsText = {"crossval --seed", "crossval --shard", "grade --shard"};

// The subcommands `phongref [parents] --help` lists, as full command paths ("crossval merge").
std::vector<std::string> subcommands(const std::string& parents) {
    const CliRun r = phongref(parents + (parents.empty() ? "" : " ") + "--help");
    std::vector<std::string> found;
    std::istringstream in(r.out);
    std::string line;
    bool listing = false;
    while (std::getline(in, line)) {
        if (line == "Subcommands:") listing = true;
        else if (listing && line.rfind("  ", 0) == 0 && line.size() > 2 && line[2] != ' ') {
            const std::string name = line.substr(2, line.find(' ', 2) - 2);
            found.push_back(parents.empty() ? name : parents + " " + name);
        } else if (listing && !line.empty() && line[0] != ' ') listing = false;
    }
    return found;
}

// "command --option" for each option whose help line gives a number type (CLI11 writes the
// type after the names: "  --aa INT:INT in [1 - 16]", "  --fail FLOAT:NUMBER in [0, 1e+30]").
std::set<std::string> numeric_options_in_help(const std::string& command) {
    const CliRun r = phongref(command + " --help");
    EXPECT_EQ(r.exit_code, 0) << command << "\n" << r.err;
    std::set<std::string> found;
    const std::regex option_line(R"(^\s+(?:-\w,)?(--[\w-]+)(?:,-\w)?\s+(INT|UINT|FLOAT|NUMBER)\b.*)");
    std::istringstream in(r.out);
    std::string line;
    std::smatch m;
    while (std::getline(in, line))
        if (std::regex_match(line, m, option_line)) found.insert(command + " " + m[1].str());
    return found;
}

TEST(FaultsCli, TheNumericOptionTableListsEveryCommandsNumericOptions) {
    const std::string dir = test::make_temp_dir("faults_cli_table");
    std::set<std::string> listed, from_help, commands;
    for (const NumericOption& o : numeric_options(dir))
        if (!kNumbersAsText.count(o.command + " " + o.option)) listed.insert(o.command + " " + o.option);
    std::vector<std::string> pending = subcommands("");
    // Every command phongref has (a new one must be looked at here too), and its subcommands.
    EXPECT_GE(pending.size(), 8u);
    while (!pending.empty()) {
        const std::string c = pending.back();
        pending.pop_back();
        commands.insert(c);
        for (const std::string& s : numeric_options_in_help(c)) from_help.insert(s);
        for (const std::string& s : subcommands(c)) pending.push_back(s);
    }
    for (const char* c : {"render", "info", "export", "crossval", "crossval merge", "convert", "compare", "grade", "grade merge", "study"})
        EXPECT_TRUE(commands.count(c)) << c << " is not among the commands found in --help";
    // The help of these must be parsed right for the check to mean anything.
    EXPECT_TRUE(from_help.count("render --aa") && from_help.count("compare --fail") && from_help.count("study --segments"));
    for (const std::string& s : from_help) EXPECT_TRUE(listed.count(s)) << s << " takes a number but is not in the table";
    for (const std::string& s : listed) EXPECT_TRUE(from_help.count(s)) << s << " is in the table but not a numeric option";
}

TEST(FaultsCli, EveryNumericOptionRefusesNanInfinitiesAndOutOfRangeValues) {
    const std::string dir = test::make_temp_dir("faults_cli_numbers");
    for (const NumericOption& o : numeric_options(dir)) {
        std::vector<std::string> bad = o.bad;
        if (!kNumbersAsText.count(o.command + " " + o.option)) bad.insert(bad.end(), kAlwaysBad.begin(), kAlwaysBad.end());
        for (const std::string& v : bad) {
            // --option=value: "-1" after a space would be read as an option name.
            const std::string args = o.command + " " + o.base + " " + o.option + "=" + test::quoted(v);
            const CliRun r = phongref(args);
            expect_one_line(r, 2, args);
            EXPECT_NE(r.err.find(o.option), std::string::npos) << args << ": the line must name the option\n" << r.err;
        }
        // A value in range passes the command line: the run then stops at the missing input.
        if (!o.good.empty()) {
            const std::string args = o.command + " " + o.base + " " + o.option + "=" + o.good;
            EXPECT_EQ(phongref(args).exit_code, 3) << args;
        }
    }
    // Nothing was written: the runs that parsed stopped at their missing input.
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 0) << dir;
}

// ---- item 5: an output that is one of the inputs ----

// Every file under dir with its bytes: what a refused run must leave as it was.
std::map<std::string, std::string> snapshot(const std::string& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
        const std::string rel = fs::relative(e.path(), dir).string();
        if (e.is_symlink()) files[rel] = "-> " + fs::read_symlink(e.path()).string();
        else if (e.is_regular_file()) files[rel] = test::read_text(e.path().string());
        else files[rel] = "(folder)";
    }
    return files;
}

// The files that differ between two snapshots, by name: a short line, not the files' bytes.
std::string changed(const std::map<std::string, std::string>& before, const std::map<std::string, std::string>& after) {
    std::string names;
    for (const auto& [name, bytes] : after)
        if (!before.count(name) || before.at(name) != bytes) names += " " + name;
    for (const auto& [name, bytes] : before)
        if (!after.count(name)) names += " -" + name;
    return names;
}

// A small valid native scene.
std::string scene_text() {
    return R"({"image": {"width": 16, "height": 12}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
        "lights": [{"type": "point", "position": [3, 4, 5]}], "materials": {"m": {"kd": [0.5, 0.5, 0.5]}},
        "objects": [{"type": "sphere", "material": "m"}]})";
}

TEST(FaultsCli, NoCommandWritesOverOneOfItsInputs) {
    const std::string dir = test::make_temp_dir("faults_cli_self");
    const std::string d = test::quoted(dir);
    test::write_text(dir + "/s.json", scene_text());
    test::write_text(dir + "/s.scene.json", scene_text());  // the sidecar `convert s.json s.obj` would write
    // Two images to compare, made by phongref itself.
    ASSERT_EQ(phongref("render " + test::quoted(dir + "/s.json") + " -q -o " + test::quoted(dir + "/a.png")).exit_code, 0);
    ASSERT_EQ(phongref("render " + test::quoted(dir + "/s.json") + " -q --aa 2 -o " + test::quoted(dir + "/b.png")).exit_code, 0);
    // Another name of a.png and of s.json in each way a name can reach a file.
    fs::create_hard_link(dir + "/a.png", dir + "/hard.png");
    fs::create_symlink(dir + "/a.png", dir + "/soft.png");
    fs::create_symlink(dir, dir + "/here");  // a folder link: here/a.png is a.png
    fs::create_hard_link(dir + "/s.json", dir + "/hard.json");
    fs::create_symlink(dir + "/s.json", dir + "/soft.pov");
    fs::create_symlink(dir + "/s.json", dir + "/soft.py");
    fs::create_symlink(dir + "/s.json", dir + "/soft.exr");
    // Reports whose files are the inputs: crossval's index.html, study's study.json, grade's
    // grades.json (a hard link to the assignment).
    fs::create_directories(dir + "/cv");
    fs::create_hard_link(dir + "/s.json", dir + "/cv/index.html");
    fs::create_directories(dir + "/cvs/s");  // a scene in the folder crossval --out cvs writes its scene "s" into
    fs::copy_file(dir + "/s.json", dir + "/cvs/s/s.json");
    fs::create_directories(dir + "/st");
    fs::create_symlink(dir + "/s.json", dir + "/st/study.json");
    fs::copy(test::source_dir() + "/examples/assignment", dir + "/assignment", fs::copy_options::recursive);
    fs::create_directories(dir + "/class/ada");
    fs::create_directories(dir + "/grades");
    fs::create_hard_link(dir + "/assignment/assignment.toml", dir + "/grades/grades.json");
    const std::string a = test::quoted(dir + "/a.png"), b = test::quoted(dir + "/b.png"), s = test::quoted(dir + "/s.json");
    const std::vector<std::string> cases = {
        "compare " + a + " " + b + " --diff " + a,
        "compare " + a + " " + b + " --diff " + test::quoted(dir + "/./a.png"),
        "compare " + a + " " + b + " --diff " + test::quoted(dir + "/hard.png"),
        "compare " + a + " " + b + " --diff " + test::quoted(dir + "/soft.png"),
        "compare " + a + " " + b + " --diff " + test::quoted(dir + "/here/a.png"),
        "compare " + s + " " + a + " --diff " + test::quoted(dir + "/hard.json"),
        "render " + s + " -o " + test::quoted(dir + "/soft.exr"),
        "render " + test::quoted(dir + "/a.png") + " -o " + test::quoted(dir + "/hard.png"),  // any name is read as a scene
        "render " + s + " -o " + test::quoted(dir + "/o.png") + " --passes " + d + " --per-light",  // passes are new files...
        "export " + s + " --to povray -o " + test::quoted(dir + "/soft.pov"),
        "export " + s + " --to blender -o " + test::quoted(dir + "/soft.py"),
        "convert " + s + " " + test::quoted(dir + "/hard.json"),
        "convert " + s + " " + test::quoted(dir + "/here/s.json"),
        "convert " + test::quoted(dir + "/s.scene.json") + " " + test::quoted(dir + "/s.obj"),  // s.obj's sidecar is s.scene.json
        "convert " + s + " " + test::quoted(dir + "/soft.pov"),
        "crossval " + test::quoted(dir + "/cv/index.html") + " --out " + test::quoted(dir + "/cv"),
        "crossval " + test::quoted(dir + "/cvs/s/s.json") + " --out " + test::quoted(dir + "/cvs"),
        "study " + s + " --out " + test::quoted(dir + "/st") + " --quick",
        "grade " + test::quoted(dir + "/assignment/assignment.toml") + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/grades"),
        "grade " + test::quoted(dir + "/assignment/assignment.toml") + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/class"),
        "grade " + test::quoted(dir + "/assignment/assignment.toml") + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/class/report"),
    };
    const auto before = snapshot(dir);
    for (const std::string& c : cases) {
        const CliRun r = phongref(c);
        if (c.find("--passes") != std::string::npos) {
            // ...but the folder holds none of them; it is the control: a render that writes no
            // input is not refused.
            EXPECT_EQ(r.exit_code, 0) << c << "\n" << r.err;
            for (const char* f : {"o.png", "ambient.exr", "diffuse.exr", "specular.exr", "normal.exr", "depth.exr", "coverage.exr",
                                  "diffuse_light0.exr", "specular_light0.exr", "lambert_light0.exr"})
                fs::remove(dir + "/" + f);
            continue;
        }
        expect_one_line(r, 2, c);
        EXPECT_NE(r.err.find("refusing"), std::string::npos) << c << "\n" << r.err;
        EXPECT_EQ(changed(before, snapshot(dir)), "") << c << ": written or removed";
    }
}

TEST(FaultsCli, RenderRefusesPassesThatAreItsInput) {
    // A pass file that is the scene: per-light passes are named after the scene's lights.
    const std::string dir = test::make_temp_dir("faults_cli_passes");
    test::write_text(dir + "/s.json", scene_text());
    fs::create_directories(dir + "/p");
    fs::create_hard_link(dir + "/s.json", dir + "/p/lambert_light0.exr");
    const auto before = snapshot(dir);
    const std::string args = "render " + test::quoted(dir + "/s.json") + " -o " + test::quoted(dir + "/o.png") + " --passes " + test::quoted(dir + "/p");
    EXPECT_EQ(phongref(args).exit_code, 0) << "without --per-light no lambert pass is written";
    fs::remove(dir + "/o.png");
    for (const auto& e : fs::directory_iterator(dir + "/p"))
        if (e.path().filename() != "lambert_light0.exr") fs::remove(e.path());
    const CliRun r = phongref(args + " --per-light");
    expect_one_line(r, 2, args);
    EXPECT_EQ(changed(before, snapshot(dir)), "") << "written or removed";
}

// ---- item 8: image reads take regular files only, bounded ----

TEST(FaultsCli, CompareRefusesFifosDevicesAndOversizedFilesAtOnce) {
    const std::string dir = test::make_temp_dir("faults_cli_fifo");
    test::write_text(dir + "/s.json", scene_text());
    ASSERT_EQ(phongref("render " + test::quoted(dir + "/s.json") + " -q -o " + test::quoted(dir + "/b.png")).exit_code, 0);
    ASSERT_EQ(phongref("render " + test::quoted(dir + "/s.json") + " -q -o " + test::quoted(dir + "/b.exr")).exit_code, 0);
    // A FIFO under each reader's extension (.png: libpng; .exr and none: OpenImageIO) and
    // /dev/zero, which has none. Reading any would wait for a writer or read forever: the
    // timeout in phongref() makes that exit 124, not a hung suite.
    for (const char* name : {"f.png", "f.exr", "f"}) ASSERT_EQ(mkfifo((dir + "/" + name).c_str(), 0600), 0);
    // A sparse file past the size limit (docs/cli.md: 16 bytes a pixel at the pixel limit, 2^26,
    // and 64 MiB: 1.06 GiB), with a PNG signature so that only the limit refuses it.
    const std::string big = dir + "/big.png";
    test::write_text(big, "\x89PNG\r\n\x1a\n");
    fs::resize_file(big, uint64_t(3) << 30);
    for (const std::string& input : {dir + "/f.png", dir + "/f.exr", dir + "/f", std::string("/dev/zero"), big}) {
        const std::string other = test::quoted(dir + (input.find(".exr") != std::string::npos ? "/b.exr" : "/b.png"));
        for (const std::string& args : {"compare " + test::quoted(input) + " " + other, "compare " + other + " " + test::quoted(input)}) {
            const CliRun r = phongref(args);
            expect_one_line(r, 3, args);
            EXPECT_NE(r.err.find(input), std::string::npos) << r.err;
            EXPECT_NE(r.err.find(input == big ? "larger than the limit" : "not a regular file"), std::string::npos) << r.err;
        }
    }
}

}  // namespace
}  // namespace phongref
