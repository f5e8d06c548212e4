// Shards tried as an attacker would: a shard comes back from a Slurm node or
// a CI artifact, which anyone who can open a pull request can make, so `crossval merge` and
// `grade merge` must refuse report names and slugs that are not one safe path component, any
// symbolic link inside a shard, and fields of another type, in one line with exit 3 and nothing
// written; and no href or src of a page, whatever names it is given, may run a script when
// clicked in a real headless Chromium. The shards are real: made by the phongref binary from a
// small reference scene (POV-Ray renders it), then edited as an attacker would.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <tuple>

#include "crossval/subprocess.h"
#include "grade/grade_report.h"
#include "image/image.h"
#include "raster/render.h"
#include "runreport/html_page.h"
#include "runreport/run_doc.h"
#include "scene/import_scene.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json read_json(const std::string& path) { return json::parse(test::read_text(path)); }
void write_json(const std::string& path, const json& j) { test::write_text(path, j.dump(1)); }

// A shard of one scene: lambert_sphere at 64 x 64 (the checks still have a few thousand covered
// pixels there; a small image keeps POV-Ray's render to a fraction of a second), made once per
// test process and copied for each attack.
const std::string& crossval_shard() {
    static const std::string shard = [] {
        const std::string dir = test::make_temp_dir("merge-crossval-base");
        json scene = read_json(test::source_dir() + "/reference_scenes/lambert_sphere.json");
        scene["image"]["width"] = 64;
        scene["image"]["height"] = 64;
        write_json(dir + "/small.json", scene);
        const auto r = test::run(test::quoted_cli() + " crossval " + dir + "/small.json --with povray --quiet --out " + dir + "/shard");
        EXPECT_LE(r.exit_code, 1) << r.output;  // 0 or 1 (a check that fails at 64 x 64 is still a run)
        return dir + "/shard";
    }();
    return shard;
}

// A fresh copy of the shard in DIR/shard (links kept as links), for one attack.
std::string crossval_copy(const std::string& dir) {
    fs::copy(crossval_shard(), dir + "/shard", fs::copy_options::recursive | fs::copy_options::copy_symlinks);
    return dir + "/shard";
}

void set_report_name(const std::string& shard, const std::string& name) {
    json doc = read_json(shard + "/crossval.json");
    doc["reports"][0]["name"] = name;
    write_json(shard + "/crossval.json", doc);
}

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// Refused as the issue asks: exit 3, one line saying why, and nothing written (OUT, which did not
// exist before, still does not).
void expect_refused(const test::CommandResult& r, const std::string& out, const std::string& says) {
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_EQ(lines(r.output), 1u) << r.output;
    EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out)) << out << " was written";
}

test::CommandResult crossval_merge(const std::string& shard, const std::string& out) {
    return test::run(test::quoted_cli() + " crossval merge " + test::quoted(shard) + " --out " + test::quoted(out));
}

// ---- crossval merge ---------------------------------------------------------------------------

// The control: an untouched real shard merges, its files copied byte for byte.
TEST(FaultsMerge, RealCrossvalShardMerges) {
    const std::string dir = test::make_temp_dir("merge-ok");
    const std::string shard = crossval_copy(dir);
    const auto r = crossval_merge(shard, dir + "/out");
    ASSERT_LE(r.exit_code, 1) << r.output;
    const std::string name = read_json(shard + "/crossval.json")["reports"][0]["name"];
    for (const char* file : {"/povray/report.json", "/povray/phongref_total.png"})
        EXPECT_EQ(test::read_text(dir + "/out/" + name + file), test::read_text(shard + "/" + name + file)) << file;
    EXPECT_TRUE(fs::exists(dir + "/out/index.html"));
}

// `a/../../../target` with `a` a link in the shard: the old merge copied DIR/evil/target (what
// the link leads to) into DIR/target, above --out.
TEST(FaultsMerge, NameThroughALinkInTheShardIsRefused) {
    const std::string dir = test::make_temp_dir("merge-link-name");
    const std::string shard = crossval_copy(dir);
    fs::create_directories(dir + "/evil/x/y/z");
    fs::create_directories(dir + "/evil/target");
    test::write_text(dir + "/evil/target/payload.txt", "payload");
    fs::create_directory_symlink(dir + "/evil/x/y/z", shard + "/a");
    set_report_name(shard, "a/../../../target");
    const std::string out = dir + "/work/out";
    fs::create_directories(dir + "/work");
    expect_refused(crossval_merge(shard, out), out, "is not one safe path component");
    EXPECT_FALSE(fs::exists(dir + "/target")) << "written above --out";
}

// `../x` read a folder beside the shard and wrote it beside --out.
TEST(FaultsMerge, DotDotNameIsRefused) {
    const std::string dir = test::make_temp_dir("merge-dotdot");
    const std::string shard = crossval_copy(dir);
    fs::create_directories(dir + "/x");
    test::write_text(dir + "/x/secret.txt", "secret");
    set_report_name(shard, "../x");
    fs::create_directories(dir + "/work");
    const std::string out = dir + "/work/out";
    expect_refused(crossval_merge(shard, out), out, "reports[0].name");
    EXPECT_FALSE(fs::exists(dir + "/work/x")) << "read outside the shard, written outside --out";
}

// The issue's `javascript:` name: it became <a href='javascript:...'> on the merged page.
TEST(FaultsMerge, JavascriptNameIsRefused) {
    const std::string dir = test::make_temp_dir("merge-js");
    const std::string shard = crossval_copy(dir);
    set_report_name(shard, "javascript:alert(document.domain)//");
    const std::string out = dir + "/out";
    expect_refused(crossval_merge(shard, out), out, "is not one safe path component");
}

// A renderer is a folder of the page's links too; and a name may not start with '.'.
TEST(FaultsMerge, UnsafeRendererAndHiddenNameAreRefused) {
    const std::string dir = test::make_temp_dir("merge-renderer");
    const std::string shard = crossval_copy(dir);
    json doc = read_json(shard + "/crossval.json");
    doc["reports"][0]["renderer"] = "../povray";
    write_json(shard + "/crossval.json", doc);
    expect_refused(crossval_merge(shard, dir + "/out"), dir + "/out", "reports[0].renderer");
    doc["reports"][0]["renderer"] = "povray";
    doc["reports"][0]["name"] = ".hidden";
    write_json(shard + "/crossval.json", doc);
    expect_refused(crossval_merge(shard, dir + "/out"), dir + "/out", "reports[0].name");
}

// A shard file that is a link to a file outside (standing in for /etc/shadow) became a regular
// file holding its bytes in the merged folder.
TEST(FaultsMerge, LinkToAFileOutsideIsRefused) {
    const std::string dir = test::make_temp_dir("merge-file-link");
    const std::string shard = crossval_copy(dir);
    test::write_text(dir + "/shadow", "root:secret-hash:19000:0:99999:7:::\n");
    const std::string name = read_json(shard + "/crossval.json")["reports"][0]["name"];
    const std::string report = shard + "/" + name + "/povray/report.json";
    fs::remove(report);
    fs::create_symlink(dir + "/shadow", report);
    const std::string out = dir + "/out";
    expect_refused(crossval_merge(shard, out), out, "report.json: is a symbolic link");
}

// A hard link in a shard to a file outside it (standing in for a file of the merging machine the
// shard's maker could not read) is a regular file to fstat; its second name gives it away.
TEST(FaultsMerge, HardLinkedFileInTheShardIsRefused) {
    const std::string dir = test::make_temp_dir("merge-hard-link");
    const std::string shard = crossval_copy(dir);
    test::write_text(dir + "/shadow", "root:secret-hash:19000:0:99999:7:::\n");
    const std::string name = read_json(shard + "/crossval.json")["reports"][0]["name"];
    const std::string report = shard + "/" + name + "/povray/report.json";
    fs::remove(report);
    fs::create_hard_link(dir + "/shadow", report);
    const std::string out = dir + "/out";
    expect_refused(crossval_merge(shard, out), out, "report.json: has 2 hard links");
}

// A folder of the shard that is a link (here the renderer's folder) is not followed either.
TEST(FaultsMerge, LinkedFolderInTheShardIsRefused) {
    const std::string dir = test::make_temp_dir("merge-dir-link");
    const std::string shard = crossval_copy(dir);
    fs::create_directories(dir + "/elsewhere");
    test::write_text(dir + "/elsewhere/report.json", "{\"secret\": 1}");
    const std::string name = read_json(shard + "/crossval.json")["reports"][0]["name"];
    fs::remove_all(shard + "/" + name + "/povray");
    fs::create_directory_symlink(dir + "/elsewhere", shard + "/" + name + "/povray");
    const std::string out = dir + "/out";
    expect_refused(crossval_merge(shard, out), out, "povray: is a symbolic link");
}

// A FIFO in a shard must not hang the merge or be copied.
TEST(FaultsMerge, FifoInTheShardIsRefused) {
    const std::string dir = test::make_temp_dir("merge-fifo");
    const std::string shard = crossval_copy(dir);
    fs::create_directories(shard + "/failed");
    ASSERT_EQ(mkfifo((shard + "/failed/x.json").c_str(), 0644), 0);
    const std::string out = dir + "/out";
    expect_refused(crossval_merge(shard, out), out, "x.json: is a FIFO");
}

// A folder of --out that is a link (left there, or made by someone else) is not written through.
TEST(FaultsMerge, LinkInTheOutputFolderIsNotWrittenThrough) {
    const std::string dir = test::make_temp_dir("merge-out-link");
    const std::string shard = crossval_copy(dir);
    const std::string name = read_json(shard + "/crossval.json")["reports"][0]["name"];
    fs::create_directories(dir + "/out");
    fs::create_directories(dir + "/victim");
    fs::create_directory_symlink(dir + "/victim", dir + "/out/" + name);
    const auto r = crossval_merge(shard, dir + "/out");
    EXPECT_EQ(r.exit_code, 3) << r.output;
    EXPECT_EQ(lines(r.output), 1u) << r.output;
    EXPECT_NE(r.output.find("out/" + name + ": is a symbolic link"), std::string::npos) << r.output;
    EXPECT_TRUE(fs::is_empty(dir + "/victim")) << "written through the link";
    EXPECT_FALSE(fs::exists(dir + "/out/crossval.json")) << "checked before anything is written";
}

// A hand-edited crossval.json with a field of another type: the error line names the field,
// in the merge and when the page is written from the folder's own file.
TEST(FaultsMerge, FieldOfAnotherTypeIsNamed) {
    const std::string dir = test::make_temp_dir("merge-type");
    const std::string shard = crossval_copy(dir);
    json doc = read_json(shard + "/crossval.json");
    doc["reports"][0]["passed"] = "yes";
    write_json(shard + "/crossval.json", doc);
    expect_refused(crossval_merge(shard, dir + "/out"), dir + "/out", "reports[0].passed: expected a boolean, not a string");
    fs::remove(shard + "/index.html");
    auto ok = write_index_html(shard, nullptr, nullptr);
    ASSERT_FALSE(ok);
    EXPECT_NE(ok.error().message.find("crossval.json: reports[0].passed: expected a boolean, not a string"), std::string::npos)
        << ok.error().message;
    EXPECT_FALSE(fs::exists(shard + "/index.html"));
    // Fields the page reads with a type, one at a time: each is named, none is a crash.
    for (const auto& [pointer, value, says] : std::vector<std::tuple<std::string, json, std::string>>{
             {"/reports/0/failures", json::array({1}), "reports[0].failures[0]: expected a string, not a number"},
             {"/reports/0/width", "wide", "reports[0].width: expected a number"},
             {"/summary/passed", json::object(), "summary.passed: expected a number, not an object"},
             {"/run/renderers", "povray", "run.renderers: expected an array, not a string"},
             {"/reports/0/checks/0", 7, "reports[0].checks[0]: expected an object, not a number"}}) {
        json edited = read_json(crossval_shard() + "/crossval.json");
        edited[json::json_pointer(pointer)] = value;
        write_json(shard + "/crossval.json", edited);
        auto w = write_index_html(shard, nullptr, nullptr);
        ASSERT_FALSE(w) << pointer;
        EXPECT_NE(w.error().message.find(says), std::string::npos) << w.error().message;
    }
}

// ---- Names crossval makes -----------------------------------------------------------------------

// Scene files whose stems are not safe components (a space, UTF-8 letters, a leading dot, "."
// itself, 200 bytes; "a b" maps to "a_b", taken, so "a_b-2", which is another file's stem) still
// run, each under a name that is one safe component, unique, and the same in every shard, so
// that the shards merge.
TEST(FaultsMerge, NamesCrossvalMakesAreSafeAndUnique) {
    const std::string dir = test::make_temp_dir("merge-names");
    fs::create_directories(dir + "/scenes");
    std::string scenes;
    // Not one of these loads (one line each, a row of the table): only the names matter here,
    // and a run with every scene failing to load writes nothing, so the small scene runs too.
    for (const std::string& stem : std::vector<std::string>{"my scene", "Zoë Ünal", ".hidden", ".", "a_b", "a b", "a_b-2", std::string(200, 'x')}) {
        const std::string path = dir + "/scenes/" + stem + ".json";
        test::write_text(path, "{");
        scenes += " " + test::quoted(path);
    }
    scenes += " " + test::quoted(fs::path(crossval_shard()).parent_path().string() + "/small.json");
    const std::string common = test::quoted_cli() + " crossval" + scenes + " --with povray --quiet";
    for (const char* s : {"1/2", "2/2"}) {
        const auto r = test::run(common + " --shard " + s + " --out " + dir + "/shard" + s[0]);
        EXPECT_EQ(r.exit_code, 4) << r.output;  // the scenes that do not load
    }
    const json merged_from[] = {read_json(dir + "/shard1/crossval.json"), read_json(dir + "/shard2/crossval.json")};
    const std::regex safe("[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}");  // the rule of docs/batch.md, written out
    std::set<std::string> names;
    for (const json& sc : merged_from[0]["run"]["scenes"]) {
        const std::string name = sc["name"];
        EXPECT_TRUE(std::regex_match(name, safe)) << name;
        EXPECT_TRUE(names.insert(name).second) << name << " twice";
    }
    EXPECT_EQ(names.size(), 9u);  // 8 broken files and the small scene
    EXPECT_EQ(merged_from[0]["run"]["scenes"], merged_from[1]["run"]["scenes"]);  // the same names on both shards
    const auto m = test::run(test::quoted_cli() + " crossval merge " + dir + "/shard1 " + dir + "/shard2 --out " + dir + "/merged");
    EXPECT_EQ(m.exit_code, 4) << m.output;  // merged; the broken scenes are still errors
    EXPECT_TRUE(fs::exists(dir + "/merged/index.html")) << m.output;
}

// ---- grade merge ------------------------------------------------------------------------------

// A real grading shard: one scene of the example assignment at 64 x 64, one student whose image
// is phongref's own render (so every criterion applies).
std::string grade_shard(const std::string& dir) {
    fs::create_directories(dir + "/a/scenes");
    fs::copy_file(test::source_dir() + "/examples/assignment/scenes/sphere.json", dir + "/a/scenes/sphere.json");
    test::write_text(dir + "/a/lab.toml", "title = \"Lab\"\nencoding = \"srgb-png\"\nwidth = 64\nheight = 64\n"
                                          "[[scenes]]\nfile = \"scenes/sphere.json\"\nimage = \"sphere.png\"\n"
                                          "[rubric]\noverall = { points = 4, tolerance = 0.01 }\n");
    auto s = import_scene(dir + "/a/scenes/sphere.json");
    EXPECT_TRUE(s) << s.error().message;
    s->scene.camera.width = s->scene.camera.height = 64;
    fs::create_directories(dir + "/class/ana");
    EXPECT_TRUE(write_image(dir + "/class/ana/sphere.png", render(s->scene).color));
    const auto r = test::run(test::quoted_cli() + " grade " + dir + "/a/lab.toml " + dir + "/class --quiet --out " + dir + "/shard");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return dir + "/shard";
}

test::CommandResult grade_merge(const std::string& shard, const std::string& out) {
    return test::run(test::quoted_cli() + " grade merge " + test::quoted(shard) + " --out " + test::quoted(out));
}

TEST(FaultsMerge, RealGradeShardMerges) {
    const std::string dir = test::make_temp_dir("merge-grade-ok");
    const std::string shard = grade_shard(dir);
    const auto r = grade_merge(shard, dir + "/out");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(test::read_text(dir + "/out/images/ana/sphere.png"), test::read_text(shard + "/images/ana/sphere.png"));
    EXPECT_TRUE(fs::exists(dir + "/out/students/ana.json"));
}

// The issue's slug `../../../x` wrote x.json and x.txt above --out.
TEST(FaultsMerge, SlugOutsideTheOutputIsRefused) {
    const std::string dir = test::make_temp_dir("merge-slug");
    const std::string shard = grade_shard(dir);
    json doc = read_json(shard + "/grades.json");
    doc["students"][0]["slug"] = "../../../x";
    write_json(shard + "/grades.json", doc);
    fs::create_directories(dir + "/w1/w2");
    const std::string out = dir + "/w1/w2/out";
    expect_refused(grade_merge(shard, out), out, "students[0].slug");
    EXPECT_FALSE(fs::exists(dir + "/w1/x.json")) << "written above --out";
    EXPECT_FALSE(fs::exists(dir + "/w1/x.txt")) << "written above --out";
    // The writer itself refuses it too, whoever calls it.
    auto w = write_class_outputs(doc, dir + "/direct");
    ASSERT_FALSE(w);
    EXPECT_NE(w.error().message.find("is not one safe path component"), std::string::npos) << w.error().message;
    EXPECT_FALSE(fs::exists(dir + "/x.json"));
}

// A link in a shard's images/, to a file outside or as a folder, was followed and its bytes copied.
TEST(FaultsMerge, LinkInTheGradeImagesIsRefused) {
    const std::string dir = test::make_temp_dir("merge-grade-link");
    const std::string shard = grade_shard(dir);
    test::write_text(dir + "/shadow", "root:secret-hash:19000:0:99999:7:::\n");
    fs::remove(shard + "/images/ana/sphere.png");
    fs::create_symlink(dir + "/shadow", shard + "/images/ana/sphere.png");
    expect_refused(grade_merge(shard, dir + "/out"), dir + "/out", "sphere.png: is a symbolic link");
    fs::remove_all(shard + "/images/ana");
    fs::create_directories(dir + "/elsewhere");
    test::write_text(dir + "/elsewhere/sphere.png", "secret");
    fs::create_directory_symlink(dir + "/elsewhere", shard + "/images/ana");
    expect_refused(grade_merge(shard, dir + "/out"), dir + "/out", "ana: is a symbolic link");
}

// ---- The pages in Chromium ------------------------------------------------------------------

// Names that try every way out of an attribute and into a script or another folder.
const std::vector<std::string> kHostile = {
    "javascript:alert(document.domain)//",
    "javascript:console.log('SCRIPT-RAN-1')",
    "\"><script>console.log('SCRIPT-RAN-2')</script>",
    "'><img src=x onerror=console.log('SCRIPT-RAN-3')>",
    "../../../etc",
    "/etc/passwd",
    "..",
    "data:text/html,<script>console.log('SCRIPT-RAN-4')</script>",
    "a\\..\\..\\b",
    "%2e%2e",
    "x?y#z",
};

// A crossval document as html_page reads it, one report per hostile name (as name, renderer and
// file names), the documented fields only.
json hostile_run_doc() {
    json doc = {{"format", kRunFormat}, {"run", {{"renderers", {"povray"}}, {"options", json::object()}}}, {"reports", json::array()}};
    for (size_t i = 0; i < kHostile.size(); ++i) {
        const std::string& h = kHostile[i];
        doc["reports"].push_back({{"index", i}, {"name", h}, {"renderer", i % 2 ? h : "povray"}, {"scene", h}, {"passed", false},
                                  {"failures", {h}}, {"width", 64}, {"height", 64},
                                  {"images", {{{"pass", "total"}, {"phongref_png", h}, {"external_png", "ok.png"}, {"phongref_exr", h},
                                               {"external_exr", h + ".exr"}, {"heat_png", h}}}}});
    }
    doc["summary"] = run_summary(doc["reports"]);
    return doc;
}

json hostile_class_doc() {
    json doc = {{"format", kGradesFormat}, {"title", kHostile[2]}, {"scenes", json::array()}, {"students", json::array()}};
    json scenes = json::array();
    for (const std::string& h : kHostile) {
        doc["scenes"].push_back({{"name", h}});
        scenes.push_back({{"scene", h}, {"graded", true}, {"score", 1}, {"possible", 2}, {"feedback", {h}}});
    }
    doc["students"].push_back({{"id", kHostile[0]}, {"slug", "ana"}, {"score", 1}, {"possible", 2}, {"scenes", scenes}});
    doc["students"].push_back({{"id", kHostile[3]}, {"slug", "b.c-d_e"}, {"score", 1}, {"possible", 2}, {"scenes", scenes}});
    return doc;
}

json hostile_study_doc() {
    json doc = {{"format", kStudyFormat}, {"scenes", json::array()}};
    for (const std::string& h : kHostile) doc["scenes"].push_back({{"name", h}, {"path", h}});
    return doc;
}

// Every href and src value of a page: a fragment or a relative path of percent-encoded
// segments, none "." or ".." (RFC 3986: unreserved characters and %XX only, so no scheme, no
// query, no authority).
void expect_only_relative_urls(const std::string& page, const std::string& which) {
    const std::regex attribute("\\b(href|src)=(['\"])(.*?)\\2|\\b(href|src)=([^\\s>'\"]+)");
    const std::regex fragment("#[A-Za-z0-9._~%-]*"), segment("[A-Za-z0-9._~%-]+");
    size_t seen = 0;
    for (auto it = std::sregex_iterator(page.begin(), page.end(), attribute); it != std::sregex_iterator(); ++it, ++seen) {
        const std::string url = (*it)[3].matched ? (*it)[3].str() : (*it)[5].str();
        if (std::regex_match(url, fragment)) continue;
        bool relative = true;
        for (size_t start = 0;;) {
            const size_t slash = url.find('/', start);
            const std::string seg = url.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
            relative = relative && std::regex_match(seg, segment) && seg != "." && seg != "..";
            if (slash == std::string::npos) break;
            start = slash + 1;
        }
        EXPECT_TRUE(relative) << which << ": " << url;
    }
    EXPECT_GT(seen, 0u) << which;
}

size_t links_in(const std::string& page) {
    size_t n = 0;
    for (size_t at = 0; (at = page.find("<a href=", at)) != std::string::npos; ++at) ++n;
    return n;
}

// Opens each page in a frame to count its links and click those to its own fragments, then once
// more per other link, all side by side, and dispatches a click on that link (which may navigate
// its frame away); alert, confirm and
// prompt log instead of blocking. The frames are same-origin with --allow-file-access-from-files.
// The harness lists the clicks it made, and "done" a second after the last.
const char* kHarness = R"HTML(<!DOCTYPE html><html><body><pre id=result></pre><script>
var pages = PAGES, waiting = 0;
function note(t) { document.getElementById('result').textContent += t + '\n'; }
function frame(page, then) {
  var f = document.createElement('iframe');
  f.src = page;
  f.onload = function() {
    f.onload = null;
    var w = f.contentWindow;
    w.alert = w.confirm = w.prompt = function() { console.log('SCRIPT-RAN-' + 'dialog'); };
    then(w, w.document.querySelectorAll('a[href]'));
  };
  document.body.appendChild(f);
}
function settled() { if (--waiting == 0) setTimeout(function() { note('done'); }, 1000); }
for (var p of pages) {
  waiting++;
  frame(p, function(page) { return function(w, links) {
    note('links ' + page + ' ' + links.length);
    for (var i = 0; i < links.length; i++) {
      if (links[i].getAttribute('href').startsWith('#')) {  // stays in the document: clicked here
        links[i].dispatchEvent(new w.MouseEvent('click', {bubbles: true, cancelable: true, view: w}));
        note('clicked ' + page + ' ' + i);
        continue;
      }
      waiting++;
      frame(page, function(k) { return function(w2, links2) {
        links2[k].dispatchEvent(new w2.MouseEvent('click', {bubbles: true, cancelable: true, view: w2}));
        note('clicked ' + page + ' ' + k);
        settled();
      }; }(i));
    }
    settled();
  }; }(p));
}
</script></body></html>
)HTML";

TEST(FaultsMerge, NoLinkOfAHostilePageRunsAScriptInChromium) {
    const std::string chromium = find_on_path("chromium");
    ASSERT_FALSE(chromium.empty()) << "chromium is installed by `bash scripts/bootstrap.sh test`";
    const std::string dir = test::make_temp_dir("merge-pages");
    // The control: a javascript: link that does run when clicked, so that a harness that could
    // not see a script run cannot pass.
    test::write_text(dir + "/control.html", "<a href=\"javascript:console.log('CONTROL-RAN')\">x</a>");
    test::write_text(dir + "/crossval.html", html_page(hostile_run_doc()));
    test::write_text(dir + "/study.html", study_page(hostile_study_doc()));
    auto w = write_class_outputs(hostile_class_doc(), dir + "/grades");
    ASSERT_TRUE(w) << w.error().message;
    const std::vector<std::string> pages = {"crossval.html", "study.html", "grades/index.html"};
    std::string harness = kHarness;
    harness.replace(harness.find("PAGES"), 5, "['control.html', 'crossval.html', 'study.html', 'grades/index.html']");
    test::write_text(dir + "/harness.html", harness);
    size_t expected_clicks = 1;
    for (const std::string& p : pages) {
        const std::string page = test::read_text(dir + "/" + p);
        expect_only_relative_urls(page, p);
        expected_clicks += links_in(page);
    }
    EXPECT_GE(expected_clicks, 1 + kHostile.size());  // the summary links every report's section

    const std::string base = test::headless_chromium(chromium, test::make_temp_dir("merge-chromium"));
    const auto dom = test::run(base + "--allow-file-access-from-files --dump-dom 'file://" + dir + "/harness.html'");
    ASSERT_EQ(dom.exit_code, 0) << dom.output;
    bool control_ran = false;
    EXPECT_NE(dom.output.find("\ndone\n"), std::string::npos) << dom.output;
    size_t clicks = 0;
    for (size_t at = 0; (at = dom.output.find("\nclicked ", at)) != std::string::npos; ++at) ++clicks;
    EXPECT_EQ(clicks, expected_clicks) << dom.output;
    // No console line of any frame says a payload ran ("SCRIPT-RAN" appears in the dumped harness
    // source, never in a console message unless something ran).
    std::istringstream out(dom.output);
    for (std::string line; std::getline(out, line);)
        if (line.find(":CONSOLE") != std::string::npos) {
            EXPECT_EQ(line.find("SCRIPT-RAN"), std::string::npos) << line;
            control_ran = control_ran || line.find("CONTROL-RAN") != std::string::npos;
        }
    EXPECT_TRUE(control_ran) << "the harness cannot see a script run:\n" << dom.output;
}

}  // namespace
}  // namespace phongref
