// `phongref grade` against hostile classes and assignments (docs/grading.md, "Limits"):
// bounded scenes, entries and held pixels, refused before any work; names that are not UTF-8,
// that are 255 bytes long or that hold control characters; the CSV formula guard; repeated keys
// in a JSON assignment; and outputs that appear whole or not at all when SIGTERM ends the run.
// Not for: grading figures (grade_test.cpp) or the page in Chromium (grade_cli_test.cpp).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "grade/grade.h"
#include "image/image.h"
#include "raster/render.h"
#include "runreport/html_page.h"
#include "scene/import_scene.h"
#include "scene/text_sanitize.h"
#include "support.h"

extern char** environ;

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string example(const std::string& file) { return test::source_dir() + "/examples/assignment/" + file; }

// The number of lines a command printed (its stdout and stderr together).
size_t lines_of(const std::string& s) {
    size_t n = 0;
    for (char c : s) n += c == '\n';
    return n + (!s.empty() && s.back() != '\n');
}

// An assignment of the example's sphere scene at width x height, one point for `overall`.
std::string small_assignment(const std::string& dir, int width, int height) {
    const json a = {{"width", width},
                    {"height", height},
                    {"scenes", {{{"file", example("scenes/sphere.json")}, {"image", "sphere.png"}}}},
                    {"rubric", {{"overall", 1}}}};
    test::write_text(dir + "/a.json", a.dump());
    return dir + "/a.json";
}

// Folder `name` under root holding phongref's render of every example scene at 256 x 256 (the
// example assignment's size), with `mistake` injected when given.
void put_student(const std::string& root, const std::string& name, std::optional<Mistake> mistake = std::nullopt) {
    fs::create_directories(root + "/" + name);
    for (const char* scene : {"sphere", "floor", "two_lights", "low_poly"}) {
        auto s = import_scene(example("scenes/" + std::string(scene) + ".json"));
        ASSERT_TRUE(s) << s.error().message;
        s->scene.camera.width = s->scene.camera.height = 256;
        RenderOptions o;
        if (mistake) o.mistakes.add(*mistake);
        ASSERT_TRUE(write_image(root + "/" + name + "/" + scene + ".png", render(s->scene, o).color));
    }
}

// "One safe component" (the naming rule the grade merge holds slugs to): 1 to 100 bytes of
// [A-Za-z0-9._-], not starting with '.'.
bool safe_component(const std::string& s) {
    static const std::regex rule("[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}");
    return std::regex_match(s, rule);
}

// ---- item 9: limits, checked before any work ----

TEST(FaultsGrade, MoreScenesThanTheLimitAreRefusedBeforeAnyIsLoaded) {
    const std::string dir = test::make_temp_dir("faults_grade_scenes");
    fs::create_directories(dir + "/class");
    // Every entry names a scene file that does not exist: an assignment refused for its count
    // never reaches the first scene; one at the limit does, and fails on that file instead.
    for (size_t count : {kMaxAssignmentScenes, kMaxAssignmentScenes + 1}) {
        json scenes = json::array();
        for (size_t i = 0; i < count; ++i) scenes.push_back({{"file", "nowhere.json"}, {"image", "s" + std::to_string(i) + ".png"}});
        test::write_text(dir + "/a.json", json{{"scenes", scenes}, {"rubric", {{"overall", 1}}}}.dump());
        const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(dir + "/a.json") + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out"));
        EXPECT_EQ(r.exit_code, 3) << r.output;
        EXPECT_EQ(lines_of(r.output), 1u) << r.output;
        const std::string want = count > kMaxAssignmentScenes ? "scenes: 101 scenes, more than the 100" : "nowhere.json";
        EXPECT_NE(r.output.find(want), std::string::npos) << r.output;
        EXPECT_FALSE(fs::exists(dir + "/out"));
    }
}

TEST(FaultsGrade, MoreEntriesThanTheLimitAreRefusedBeforeAnyWork) {
    const std::string dir = test::make_temp_dir("faults_grade_entries");
    const std::string a = small_assignment(dir, 8, 8);
    fs::create_directories(dir + "/class");
    for (size_t i = 0; i <= kMaxSubmissionEntries; ++i) fs::create_directory(dir + "/class/" + std::to_string(i));
    const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(a) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out") + " --quiet");
    EXPECT_EQ(r.exit_code, 3) << r.output.substr(0, 2000);
    EXPECT_EQ(lines_of(r.output), 1u) << r.output.substr(0, 2000);
    EXPECT_NE(r.output.find("more than 10000 entries"), std::string::npos) << r.output.substr(0, 2000);
    EXPECT_FALSE(fs::exists(dir + "/out"));  // no reference rendered, no folder made
}

TEST(FaultsGrade, MoreHeldPixelsThanTheLimitAreRefusedBeforeAnyWork) {
    const std::string dir = test::make_temp_dir("faults_grade_pixels");
    // 8192 x 8192 is 2^26 pixels: four students hold 2^28, the limit; five are refused (before
    // the 8192 x 8192 reference is rendered).
    const std::string a = small_assignment(dir, 8192, 8192);
    for (int i = 0; i < 5; ++i) fs::create_directories(dir + "/class/s" + std::to_string(i));
    const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(a) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out"));
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_EQ(lines_of(r.output), 1u) << r.output;
    EXPECT_NE(r.output.find("5 students at 8192x8192"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/out"));
}

// ---- item 10: a name that is not UTF-8 ----

TEST(FaultsGrade, NonUtf8FolderNameIsGradedWithTheReplacementCharacter) {
    const std::string dir = test::make_temp_dir("faults_grade_utf8");
    const std::string bad = "bad\xff\xfe name";  // 0xff and 0xfe never occur in UTF-8 (RFC 3629)
    put_student(dir + "/class", bad);
    put_student(dir + "/class", "ana");
    const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(example("assignment.toml")) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json doc = json::parse(test::read_text(dir + "/out/grades.json"));
    ASSERT_EQ(doc["students"].size(), 2u);
    std::set<std::string> ids;
    for (const json& st : doc["students"]) ids.insert(st["id"].get<std::string>());
    // Each byte that begins no UTF-8 sequence becomes U+FFFD (EF BF BD).
    EXPECT_TRUE(ids.count("bad\xef\xbf\xbd\xef\xbf\xbd name")) << doc["students"][0]["id"];
    for (const json& st : doc["students"]) {
        EXPECT_DOUBLE_EQ(st["score"].get<double>(), st["possible"].get<double>()) << st["id"];
        EXPECT_TRUE(fs::exists(dir + "/out/students/" + st["slug"].get<std::string>() + ".txt")) << st["slug"];
    }
    for (const char* f : {"index.html", "gradebook.csv"}) EXPECT_TRUE(fs::exists(dir + "/out/" + f)) << f;
    EXPECT_EQ(r.output.find("\xff"), std::string::npos) << "a raw 0xff byte reached the terminal";
}

// The sanitiser against RFC 3629's table of well-formed sequences: what it forbids (overlong
// forms, surrogates, code points above U+10FFFF, truncated and stray continuation bytes) is
// replaced byte by byte; every well-formed sequence, the longest ones included, is kept.
TEST(FaultsGrade, SanitiserKeepsWellFormedUtf8AndReplacesTheRest) {
    const std::string fffd = "\xef\xbf\xbd";
    auto times = [&](int n) {
        std::string r;
        for (int i = 0; i < n; ++i) r += fffd;
        return r;
    };
    EXPECT_EQ(valid_utf8("Zo\xc3\xab \xe5\xad\xa6 \xf0\x9f\x98\x80 \xf4\x8f\xbf\xbf"),
              "Zo\xc3\xab \xe5\xad\xa6 \xf0\x9f\x98\x80 \xf4\x8f\xbf\xbf");  // U+00EB, U+5B66, U+1F600, U+10FFFF
    EXPECT_EQ(valid_utf8("\xc0\xaf"), times(2));          // '/' written in two bytes
    EXPECT_EQ(valid_utf8("\xe0\x80\xaf"), times(3));      // '/' written in three bytes
    EXPECT_EQ(valid_utf8("\xed\xa0\x80"), times(3));      // the surrogate U+D800
    EXPECT_EQ(valid_utf8("\xf4\x90\x80\x80"), times(4));  // U+110000
    EXPECT_EQ(valid_utf8("a\xe2\x82"), "a" + times(2));    // cut short
    EXPECT_EQ(valid_utf8("\x80z"), times(1) + "z");          // a stray continuation byte
    // Control characters become the escapes error messages use; a second pass changes nothing.
    const std::string once = printable_text("a\x1b\x07\x7f\xc2\x9b\n\xff");
    EXPECT_EQ(once, "a\\x1b\\x07\\x7f\\u009b\\n" + fffd);
    EXPECT_EQ(printable_text(once), once);
}

// ---- item 11: long names ----

TEST(FaultsGrade, NamesUpToTheFileSystemLimitGetBoundedUniqueSlugs) {
    const std::string dir = test::make_temp_dir("faults_grade_long");
    std::string cjk60, cjk85;
    for (int i = 0; i < 60; ++i) cjk60 += "\xe5\xad\xa6";  // U+5B66, 3 bytes: 180 bytes
    for (int i = 0; i < 85; ++i) cjk85 += "\xe7\x94\x9f";  // U+751F: 255 bytes
    const std::vector<std::string> names = {
        cjk60, cjk85, std::string(250, 'a'), std::string(255, 'b'),
        // 255 bytes that differ only in the last, far beyond any readable prefix.
        std::string(254, 'c') + "1", std::string(254, 'c') + "2",
        // Names that escaping alone made equal before ('_' was kept as it is).
        "x y", "x_20y", "ana"};
    for (const std::string& n : names) ASSERT_TRUE(fs::create_directories(dir + "/class/" + n)) << n.size();
    // No images: every scene is "missing", which is enough to make every file of every student.
    const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(example("assignment.toml")) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out") + " --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json doc = json::parse(test::read_text(dir + "/out/grades.json"));
    ASSERT_EQ(doc["students"].size(), names.size());
    std::set<std::string> slugs, ids;
    for (const json& st : doc["students"]) {
        const std::string slug = st["slug"].get<std::string>();
        ids.insert(st["id"].get<std::string>());
        EXPECT_LE(slug.size(), 64u) << slug;  // the documented bound (docs/grading.md)
        EXPECT_TRUE(safe_component(slug)) << slug;
        EXPECT_TRUE(slugs.insert(slug).second) << "slug given twice: " << slug;
        EXPECT_TRUE(fs::is_regular_file(dir + "/out/students/" + slug + ".json")) << slug;
        EXPECT_TRUE(fs::is_regular_file(dir + "/out/students/" + slug + ".txt")) << slug;
        EXPECT_TRUE(fs::is_directory(dir + "/out/images/" + slug)) << slug;
    }
    EXPECT_EQ(ids, std::set<std::string>(names.begin(), names.end()));  // the names themselves, unchanged
    EXPECT_EQ(slug_of("ana"), "ana");  // a plain short name stays readable as it is
    EXPECT_EQ(slug_of(std::string(250, 'a')).substr(0, 46), std::string(46, 'a'));  // with a readable prefix
}

// ---- item 12: control characters ----

TEST(FaultsGrade, ControlCharactersAreVisibleEscapesInEveryOutput) {
    const std::string dir = test::make_temp_dir("faults_grade_ctl");
    // ESC ] 0 ; ... BEL retitles a terminal and ESC [ 2 J clears it; DEL, a C1 CSI (U+009B),
    // a CR that would hide a CSV cell's start, and TAB.
    const std::string evil = "evil\x1b]0;pwned\x07\x1b[2J\x7f\xc2\x9bx\r=1\tz";
    put_student(dir + "/class", evil);
    test::write_text(dir + "/class/stray\x1b[31m.txt", "an ignored entry with ESC in its name");
    const std::string out = dir + "/out";
    const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(example("assignment.toml")) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    // No control character but the line breaks the formats use themselves.
    auto controls = [](const std::string& s) {
        size_t n = 0;
        for (size_t i = 0; i < s.size(); ++i) {
            const unsigned char c = static_cast<unsigned char>(s[i]);
            if ((c < 0x20 && c != '\n') || c == 0x7f) ++n;
            if (c == 0xc2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) >= 0x80 && static_cast<unsigned char>(s[i + 1]) <= 0x9f) ++n;
        }
        return n;
    };
    EXPECT_EQ(controls(r.output), 0u) << "the terminal";
    const json doc = json::parse(test::read_text(out + "/grades.json"));
    const std::string slug = doc["students"][0]["slug"].get<std::string>();
    const std::string shown = "evil\\x1b]0;pwned\\x07\\x1b[2J\\x7f\\u009bx\\r=1\\tz";  // as escape_input writes them
    for (const std::string& f : {out + "/students/" + slug + ".txt", out + "/gradebook.csv", out + "/index.html", out + "/grades.json",
                                 out + "/students/" + slug + ".json"}) {
        const std::string text = test::read_text(f);
        EXPECT_EQ(controls(text), 0u) << f;
        if (f.find(".json") == std::string::npos) {
            EXPECT_NE(text.find(shown), std::string::npos) << f;
        }
    }
    EXPECT_EQ(doc["students"][0]["id"], shown);
    EXPECT_EQ(doc["ignored"][0], "stray\\x1b[31m.txt");
}

// ---- item 13: the CSV formula guard ----

TEST(FaultsGrade, CsvGuardCoversEveryCharacterOwaspLists) {
    // OWASP "CSV Injection": a cell beginning with = + - @ TAB or CR; each must come out as text,
    // with ' before it (inside the quotes RFC 4180 asks for when the cell holds a CR).
    for (const std::string lead : {"=", "+", "-", "@", "\t", "\r"}) {
        const std::string cell = csv_field(lead + "=1+1");
        const std::string unquoted = cell[0] == '"' ? cell.substr(1) : cell;
        EXPECT_EQ(unquoted.rfind("'" + lead, 0), 0u) << "lead byte " << int(lead[0]) << ": " << cell;
    }
    EXPECT_EQ(csv_field("a\t=1"), "a\t=1");  // only the first character starts a formula
}

// ---- item 14: repeated keys ----

TEST(FaultsGrade, RepeatedKeyIsRefusedInJsonAsInToml) {
    const std::string dir = test::make_temp_dir("faults_grade_dup");
    fs::create_directories(dir + "/class");
    const std::string scene = example("scenes/sphere.json");
    struct Case {
        const char* file;
        std::string text, place;
    };
    const std::vector<Case> cases = {
        {"rubric.json", "{\"scenes\": [{\"file\": \"" + scene + "\", \"image\": \"s.png\"}], \"rubric\": {\"overall\": 1, \"overall\": 4}}",
         "a.json: /rubric/overall: key 'overall' appears twice"},
        {"scene.json", "{\"scenes\": [{\"file\": \"" + scene + "\", \"image\": \"s.png\", \"image\": \"t.png\"}], \"rubric\": {\"overall\": 1}}",
         "a.json: /scenes/0/image: key 'image' appears twice"},
        {"top.json", "{\"width\": 64, \"scenes\": [{\"file\": \"" + scene + "\", \"image\": \"s.png\"}], \"rubric\": {\"overall\": 1}, \"width\": 32}",
         "a.json: /width: key 'width' appears twice"},
        {"rubric.toml", "[[scenes]]\nfile = \"" + scene + "\"\nimage = \"s.png\"\n[rubric]\noverall = 1\noverall = 4\n", "a.toml:6:"},
    };
    for (const Case& c : cases) {
        const std::string path = dir + "/a" + fs::path(c.file).extension().string();
        test::write_text(path, c.text);
        const auto r = test::run(test::quoted_cli() + " grade " + test::quoted(path) + " " + test::quoted(dir + "/class") + " --out " + test::quoted(dir + "/out"));
        EXPECT_EQ(r.exit_code, 3) << c.file << ": " << r.output;
        EXPECT_EQ(lines_of(r.output), 1u) << c.file << ": " << r.output;
        EXPECT_NE(r.output.find(c.place), std::string::npos) << c.file << ": " << r.output;
        EXPECT_FALSE(fs::exists(dir + "/out")) << c.file;
    }
}

// ---- item 18: SIGTERM over the whole run ----

// Every path under `dir`, relative to it, with a trailing '/' for folders.
std::set<std::string> tree(const std::string& dir) {
    std::set<std::string> t;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        t.insert(fs::relative(e.path(), dir).string() + (e.is_directory() ? "/" : ""));
    return t;
}

// Starts `phongref grade` with its output thrown away; the pid.
pid_t spawn_grade(const std::string& assignment, const std::string& root, const std::string& out) {
    const std::string exe = test::cli_path();
    const char* argv[] = {exe.c_str(), "grade", assignment.c_str(), root.c_str(), "--out", out.c_str(), "--quiet", nullptr};
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, const_cast<char**>(argv), environ);
    posix_spawn_file_actions_destroy(&actions);
    return rc == 0 ? pid : -1;
}

TEST(FaultsGrade, SigtermAtAnyMomentLeavesTheOutputWholeOrAsItWas) {
    const std::string dir = test::make_temp_dir("faults_grade_sweep");
    const std::string assignment = example("assignment.toml"), root = dir + "/class";
    // Four students, two with a mistake (so that the run diagnoses too), and an older result of
    // another class that a run into an existing --out replaces.
    put_student(root, "ana");
    put_student(root, "ben", Mistake::swapped_model);
    put_student(root, "cleo");
    put_student(root, "dan", Mistake::no_attenuation);
    put_student(dir + "/old_class", "old");
    ASSERT_EQ(test::run(test::quoted_cli() + " grade " + test::quoted(assignment) + " " + test::quoted(dir + "/old_class") + " --out " + test::quoted(dir + "/old") + " --quiet").exit_code, 0);

    // The calibration run: the complete result, and how long a run takes on this machine now.
    const auto start = std::chrono::steady_clock::now();
    const auto full = test::run(test::quoted_cli() + " grade " + test::quoted(assignment) + " " + test::quoted(root) + " --out " + test::quoted(dir + "/full") + " --quiet");
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_EQ(full.exit_code, 0) << full.output;
    const std::set<std::string> whole = tree(dir + "/full"), old = tree(dir + "/old");
    const std::string whole_grades = test::read_text(dir + "/full/grades.json"), old_grades = test::read_text(dir + "/old/grades.json");
    ASSERT_NE(whole, old);

    // The signal at 12 moments spread over 1.25 times the measured run (the last ones after a
    // run of calibration speed has finished), half into a fresh --out, half into one holding the
    // older result. The moments come from the calibration, so a slow or loaded machine moves
    // them along with the run; what is checked holds at any moment.
    constexpr int kMoments = 12;
    int signalled = 0;
    for (int k = 0; k < kMoments; ++k) {
        const bool existing = k % 2 == 1;
        const std::string out = dir + "/sweep" + std::to_string(k);
        if (existing) fs::copy(dir + "/old", out, fs::copy_options::recursive);
        const pid_t pid = spawn_grade(assignment, root, out);
        ASSERT_GT(pid, 0);
        std::this_thread::sleep_for(std::chrono::duration<double>(1.25 * seconds * (k + 0.5) / kMoments));
        kill(pid, SIGTERM);
        int status = 0;
        ASSERT_EQ(waitpid(pid, &status, 0), pid);
        if (WIFSIGNALED(status)) {
            EXPECT_EQ(WTERMSIG(status), SIGTERM) << k;
            ++signalled;
        } else {
            EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << k << ": status " << status;
        }
        const std::string when = "moment " + std::to_string(k) + " of " + std::to_string(kMoments) + (existing ? ", existing --out" : "");
        if (!fs::exists(out)) {
            EXPECT_FALSE(existing) << when << ": the older result is gone";
        } else {
            const std::set<std::string> now = tree(out);
            const bool complete = now == whole && test::read_text(out + "/grades.json") == whole_grades;
            const bool unchanged = existing && now == old && test::read_text(out + "/grades.json") == old_grades;
            EXPECT_TRUE(complete || unchanged) << when << ": " << now.size() << " entries, neither the whole result ("
                                               << whole.size() << ") nor the older one (" << old.size() << ")";
        }
        // Nothing of the run is left beside --out either (its staging folder is hidden there).
        for (const auto& e : fs::directory_iterator(dir))
            EXPECT_EQ(e.path().filename().string().find(".sweep"), std::string::npos) << when << ": " << e.path();
    }
    // The early moments fall well inside the run: a sweep where no run was cut short checked
    // nothing about interrupted runs.
    EXPECT_GT(signalled, 0);
    std::printf("calibration run %.2f s; %d of %d runs ended by SIGTERM, the rest finished\n", seconds, signalled, kMoments);
}

}  // namespace
}  // namespace phongref
