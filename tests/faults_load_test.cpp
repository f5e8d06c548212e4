// Faults and bad input, the loader's side: each bad input the probe found is refused
// with exit 3 and one line naming the file, the place and the cause, and the loader stays linear
// in the size of what it reads. The command-side items (render, export, crossval) are in
// faults_output_test.cpp.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "scene/import_scene.h"
#include "scene/load_scene.h"
#include "base/read_file.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// A small valid scene; tests put their bad parts into it.
json base_scene() {
    return json::parse(R"({"image": {"width": 32, "height": 24},
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
        "lights": [{"type": "point", "position": [3, 4, 5]}],
        "materials": {"m": {"kd": [0.5, 0.5, 0.5]}},
        "objects": [{"type": "sphere", "material": "m"}]})");
}


// `phongref info FILE`: its exit code and output.
test::CommandResult info(const std::string& file) { return test::run(test::quoted(test::cli_path()) + " info " + test::quoted(file)); }

// The output is one line (a final newline only) that starts "phongref: " and names the file.
void expect_one_line_error(const test::CommandResult& r, const std::string& file) {
    EXPECT_EQ(r.exit_code, 3) << r.output;
    ASSERT_FALSE(r.output.empty());
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_EQ(r.output.back(), '\n');
    EXPECT_EQ(r.output.rfind("phongref: ", 0), 0u) << r.output;
    EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
}

// ---- item 3: only regular files, bounded; an OBJ's mtllib is never opened ----

TEST(FaultsLoad, DeviceAndFifoAreRefusedBeforeReading) {
    // /dev/zero would be read forever; the refusal must come at once (the time bound only says
    // "did not read the device": 10 s is far above the milliseconds a refusal takes).
    const auto start = std::chrono::steady_clock::now();
    const auto r = info("/dev/zero");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
    expect_one_line_error(r, "/dev/zero");
    const std::string dir = test::make_temp_dir("faults_fifo");
    const std::string fifo = dir + "/scene.json";
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    expect_one_line_error(info(fifo), fifo);  // opening a FIFO for reading would block forever
}

TEST(FaultsLoad, FileSizeLimitIsStated) {
    const std::string dir = test::make_temp_dir("faults_size");
    const std::string file = dir + "/big.json";
    test::write_text(file, std::string(2000, ' '));
    // 1000 bytes: below the file's 2000, so the limit must refuse it, naming the limit.
    auto r = read_regular_file(file, 1000);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("1000"), std::string::npos) << r.error().message;
}

TEST(FaultsLoad, ObjMtllibNamingAFifoIsNeverOpened) {
    const std::string dir = test::make_temp_dir("faults_mtllib");
    ASSERT_EQ(mkfifo((dir + "/m.mtl").c_str(), 0600), 0);
    test::write_text(dir + "/mesh.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    json s = base_scene();
    s["objects"] = json::array({{{"type", "obj"}, {"material", "m"}, {"file", "mesh.obj"}}});
    test::write_text(dir + "/s.json", s.dump());
    // Reading the FIFO would block: `timeout 20` turns a hang into exit 124.
    const auto r = test::run("timeout 20 " + test::quoted(test::cli_path()) + " info " + test::quoted(dir + "/s.json"));
    EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(FaultsLoad, DirectoryAsSceneSaysSo) {
    const std::string dir = test::make_temp_dir("faults_dir");
    fs::create_directories(dir + "/scene.json");
    const auto r = info(dir + "/scene.json");
    expect_one_line_error(r, dir + "/scene.json");
    EXPECT_NE(r.output.find("directory"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("syntax"), std::string::npos) << r.output;
}

// ---- item 4: linear loading ----

// A scene with n materials named m0 .. m{n-1}, the one object using the last.
std::string many_materials(size_t n) {
    std::string text = R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
        "materials": {)";
    for (size_t i = 0; i < n; ++i) text += (i ? ",\"m" : "\"m") + std::to_string(i) + "\":{\"kd\":0.5}";
    return text + "}, \"objects\": [{\"type\": \"sphere\", \"material\": \"m" + std::to_string(n - 1) + "\"}]}";
}

// CPU seconds this thread spent in f: time the machine's other processes take is not counted,
// so two measurements in one process compare the work done, not the load on the machine.
template <class F>
double thread_cpu_seconds(F&& f) {
    timespec a{}, b{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    f();
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    return double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec);
}

// The least CPU time of each of two jobs over `rounds` rounds, the jobs taking turns (a and b
// alternate, so a slow spell of the machine - caches taken by others, a lower clock - falls on
// both), as {a, b}. The least, because noise only ever adds time.
template <class A, class B>
std::pair<double, double> least_cpu_seconds(int rounds, A&& a, B&& b) {
    double ta = 1e300, tb = 1e300;
    for (int r = 0; r < rounds; ++r) {
        ta = std::min(ta, thread_cpu_seconds(a));
        tb = std::min(tb, thread_cpu_seconds(b));
    }
    return {ta, tb};
}

void expect_loads(const std::string& text) {
    auto s = load_scene_text(text, "many.json", ".");
    EXPECT_TRUE(s) << s.error().message;
}

TEST(FaultsLoad, SiblingKeysLoadInLinearTime) {
    // 20k took 2.2 s and 80k 55 s with the quadratic check. Ten times the materials:
    // linear work is 10x (12x with the sort by name, n log n), quadratic 100x. The two loads are
    // measured in CPU time of this thread, in turns, least of 5 (least_cpu_seconds), so the ratio
    // is the work's, whatever the machine's speed or load; 40x lies between 12x and 100x with
    // room on both sides (cache misses grow a little with the larger document). The speed goal
    // itself (10^6 materials) is bench/load_bench.cpp's, not a test's.
    const std::string small_text = many_materials(20000), large_text = many_materials(200000);
    const auto [small, large] = least_cpu_seconds(5, [&] { expect_loads(small_text); }, [&] { expect_loads(large_text); });
    EXPECT_LT(large, 40 * small) << "20k: " << small << " s, 200k: " << large << " s (CPU)";
}

TEST(FaultsLoad, DuplicateKeysStillFoundWithEscapedPointer) {
    const std::string text = R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},
        "materials": {"a/b~c": {"kd": 0.5, "kd": 0.2}}, "objects": [{"type": "box"}, {"type": "box", "n": [1, {"x": 1, "x": 2}]}]})";
    auto s = load_scene_text(text, "dup.json", ".");
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().message, "dup.json: /materials/a~1b~0c/kd: key 'kd' appears twice in this object (a JSON parser keeps only one of them)");
    const std::string inner = R"({"objects": [{"type": "box"}, {"type": "box", "n": [1, {"x": 1, "x": 2}]}]})";
    auto t = load_scene_text(inner, "dup.json", ".");
    ASSERT_FALSE(t);
    EXPECT_NE(t.error().message.find("dup.json: /objects/1/n/1/x: key 'x' appears twice"), std::string::npos) << t.error().message;
}

// The top-level materials are read one by one while parsing, outside the tree (bench/README.md,
// "Loading a large scene"): their repeated names, their order and their errors must still be what
// the tree gave. Each case here is one way that reading could differ.
TEST(FaultsLoad, MaterialsReadWhileParsingKeepTheTreesBehaviour) {
    const std::string head = R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40}, )";
    // A repeated material name is a repeated key, at its pointer.
    auto a = load_scene_text(head + R"("materials": {"x": {}, "y": {}, "x": {"kd": 1}}, "objects": []})", "m.json", ".");
    ASSERT_FALSE(a);
    EXPECT_EQ(a.error().message, "m.json: /materials/x: key 'x' appears twice in this object (a JSON parser keeps only one of them)");
    // The first repeat in the document is reported, whether it is among the materials or not.
    auto b = load_scene_text(head + R"("materials": {"x": {}, "x": {}}, "objects": [], "objects": []})", "m.json", ".");
    ASSERT_FALSE(b);
    EXPECT_NE(b.error().message.find("/materials/x: key 'x'"), std::string::npos) << b.error().message;
    auto c = load_scene_text(R"({"objects": [], "objects": [], )" + head.substr(1) + R"("materials": {"x": {}, "x": {}}})", "m.json", ".");
    ASSERT_FALSE(c);
    EXPECT_NE(c.error().message.find("/objects: key 'objects'"), std::string::npos) << c.error().message;
    // A syntax error after a bad material is reported first (the tree was parsed whole first).
    auto d = load_scene_text(head + R"("materials": {"x": {"kd": -1}}, "objects": [}})", "m.json", ".");
    ASSERT_FALSE(d);
    EXPECT_NE(d.error().message.find("m.json:1:"), std::string::npos) << d.error().message;
    // Of two bad materials the first in name order is reported ("a" < "b", though "b" comes first),
    // and only after the sections read before the materials (an unknown shading here).
    auto e = load_scene_text(head + R"("materials": {"b": {"kd": -1}, "a": {"ks": -1}}, "objects": []})", "m.json", ".");
    ASSERT_FALSE(e);
    EXPECT_NE(e.error().message.find("m.json: /materials/a/ks: "), std::string::npos) << e.error().message;
    auto f = load_scene_text(head + R"("shading": "none", "materials": {"b": {"kd": -1}}, "objects": []})", "m.json", ".");
    ASSERT_FALSE(f);
    EXPECT_NE(f.error().message.find("/shading"), std::string::npos) << f.error().message;
    // Materials are indexed in name order (byte order: "m10" < "m2"), as objects name them;
    // "m9" and "m9x" share their first bytes, which the sort's 8-byte prefix must not confuse.
    auto g = load_scene_text(head + R"("materials": {"m2": {"kd": 0.2}, "m10": {"kd": 0.1}, "m9x": {"kd": 0.4}, "m9": {"kd": 0.3},
        "longer-than-8-b": {"kd": 0.6}, "longer-than-8-a": {"kd": 0.5}},
        "objects": [{"type": "sphere", "material": "m2"}, {"type": "sphere", "material": "longer-than-8-b"}]})", "m.json", ".");
    ASSERT_TRUE(g) << g.error().message;
    std::vector<std::string> names;
    for (const Material& m : g->materials) names.push_back(m.name);
    EXPECT_EQ(names, (std::vector<std::string>{"longer-than-8-a", "longer-than-8-b", "m10", "m2", "m9", "m9x"}));
    EXPECT_EQ(g->objects[0].material, 3);
    EXPECT_EQ(g->objects[1].material, 1);
    EXPECT_EQ(g->materials[3].kd.r, 0.2);
    // "materials" that is not an object, or nested below the top level, takes the tree's path.
    auto h = load_scene_text(head + R"("materials": [], "objects": []})", "m.json", ".");
    ASSERT_FALSE(h);
    EXPECT_NE(h.error().message.find("/materials: materials must be an object"), std::string::npos) << h.error().message;
}

// The top-level materials are read straight from the parser's events, without a tree, unless
// a field is not of the plain shape (then the tree is rebuilt at that point). Generated
// materials, valid and with one defect each at a random place among their fields, must read
// as the generator wrote them, or fail at the defect's pointer with the Reader's own words.
TEST(FaultsLoad, GeneratedMaterialsReadAsWritten) {
    std::mt19937 rng(13);
    auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
    auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
    auto num = [](double d) {
        char b[40];
        std::snprintf(b, sizeof b, "%.17g", d);
        return std::string(b);
    };
    const char* colour_keys[4] = {"ka", "kd", "ks", "ke"};
    struct Defect {
        std::string key, text, pointer_suffix, cause;
    };
    // Each defect: the field as written, where the error points below the material, and a part of
    // the message that says the cause (the wording of Reader's checks).
    auto defect = [&](const std::string& k) -> Defect {
        switch (pick(12)) {
            case 0: return {k, "[0.1, 0.2, 0.3, 0.4]", k, k + " has 4 components, expected 3"};
            case 1: return {k, "[0.1, 0.2]", k, k + " has 2 components, expected 3"};
            case 2: return {k, "[[0.1], 0.2, 0.3]", k + "/0", k + "[0] must be a number, got array"};
            case 3: return {k, "[0.1, -0.5, 0.3]", k, k + " has a negative component (-0.5)"};
            case 4: return {k, "\"red\"", k, k + " must be a number or an array of 3 numbers, got string"};
            case 5: return {k, "[0.1, 2e13, 0.3]", k + "/1", k + "[1] is 2e+13, beyond the supported magnitude 1e12"};
            case 6: return {k, "{}", k, k + " must be a number or an array of 3 numbers, got object"};
            case 7: return {k, "true", k, k + " must be a number or an array of 3 numbers, got boolean"};
            case 8: return {"shininess", "[5]", "shininess", "shininess must be a number, got array"};
            case 9: return {"shininess", "-2", "shininess", "shininess is -2, must be >= 0"};
            case 10: return {"model", "\"blinn\"", "model", "unknown model 'blinn'"};
            default: return {"kdd", "[1, 0, 0]", "kdd", "unknown key 'kdd'"};
        }
    };
    const std::string head = R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40}, "materials": {)";
    int failures_checked = 0, materials_checked = 0;
    for (int doc = 0; doc < 300; ++doc) {
        const int count = 1 + pick(6);
        const int bad = doc % 3 == 0 ? -1 : pick(count);  // a third of the documents are valid
        std::vector<Material> expected(static_cast<size_t>(count));
        Defect wrong;
        std::string text = head;
        for (int i = 0; i < count; ++i) {
            Material& m = expected[size_t(i)];
            m.name = "mat" + std::to_string(count - i);  // written in reverse name order
            std::vector<std::string> fields;
            for (int c = 0; c < 4; ++c) {
                if (pick(2)) continue;
                Rgbd v;
                std::string t;
                if (pick(3) == 0) {  // grey: one number, sometimes an integer or -0
                    const double g = pick(4) == 0 ? double(pick(3)) : pick(8) == 0 ? -0.0 : uniform(0, 2);
                    v = {g, g, g};
                    t = pick(2) && g == std::floor(g) && !std::signbit(g) ? std::to_string(int(g)) : num(g);
                } else {
                    v = {uniform(0, 1), uniform(0, 1e3), double(pick(5))};
                    t = "[" + num(v.r) + ", " + num(v.g) + ", " + std::to_string(int(v.b)) + "]";
                }
                (c == 0 ? m.ka : c == 1 ? m.kd : c == 2 ? m.ks : m.ke) = v;
                fields.push_back(std::string("\"") + colour_keys[c] + "\": " + t);
            }
            if (pick(2)) {
                m.shininess = pick(4) == 0 ? 0.0 : uniform(0, 1e4);
                fields.push_back("\"shininess\": " + num(m.shininess));
            }
            if (pick(2)) {
                m.model = pick(2) ? SpecularModel::phong : SpecularModel::blinn_phong;
                fields.push_back(std::string("\"model\": \"") + (m.model == SpecularModel::phong ? "phong" : "blinn-phong") + "\"");
            }
            if (i == bad) {
                wrong = defect(colour_keys[pick(4)]);
                // A defect on a key the material already has is a repeated key instead.
                const std::string written = "\"" + wrong.key + "\": ";
                for (const std::string& f : fields)
                    if (f.rfind(written, 0) == 0) wrong.cause = "key '" + wrong.key + "' appears twice", wrong.pointer_suffix = wrong.key;
                fields.insert(fields.begin() + pick(int(fields.size()) + 1), written + wrong.text);
            }
            text += (i ? ", \"" : "\"") + m.name + "\": {";
            for (size_t f = 0; f < fields.size(); ++f) text += (f ? ", " : "") + fields[f];
            text += "}";
        }
        text += R"(}, "objects": []})";
        auto r = load_scene_text(text, "gen.json", ".");
        if (bad >= 0) {
            ASSERT_FALSE(r) << text;
            const std::string at = "gen.json: /materials/" + expected[size_t(bad)].name + "/" + wrong.pointer_suffix + ": ";
            EXPECT_EQ(r.error().message.rfind(at, 0), 0u) << r.error().message << "\n" << text;
            EXPECT_NE(r.error().message.find(wrong.cause), std::string::npos) << r.error().message << "\n" << text;
            ++failures_checked;
            continue;
        }
        ASSERT_TRUE(r) << r.error().message << "\n" << text;
        std::reverse(expected.begin(), expected.end());  // the scene holds them in name order
        ASSERT_EQ(r->materials.size(), expected.size());
        for (size_t i = 0; i < expected.size(); ++i) {
            EXPECT_EQ(r->materials[i], expected[i]) << r->materials[i].name << "\n" << text;
            ++materials_checked;
        }
    }
    // Enough of both kinds for the generator to have reached every defect and field shape.
    EXPECT_GT(failures_checked, 150);
    EXPECT_GT(materials_checked, 200);
}

TEST(FaultsLoad, LongUnknownNameIsAnsweredQuickly) {
    json s = base_scene();
    for (int i = 0; i < 2000; ++i) s["materials"]["m" + std::to_string(i) + std::string(100, 'a')] = json::object();
    // The calibration: the same document but for the object's material, a known name, with the
    // long name elsewhere (the object's name), so that both parse the same bytes.
    json known = s;
    known["objects"][0]["name"] = std::string(100000, 'a');
    known["objects"][0]["material"] = "m0" + std::string(100, 'a');
    s["objects"][0]["material"] = std::string(100000, 'a');
    const std::string text = s.dump(), known_text = known.dump();
    Expected<Scene> r = Error{"not loaded"};
    const auto [unknown, loaded] = least_cpu_seconds(
        3, [&] { r = load_scene_text(text, "long.json", "."); }, [&] { expect_loads(known_text); });
    ASSERT_FALSE(r);
    // 18.7 s against ~10 ms of parsing before: comparing the name with each of the
    // 2000 candidates letter by letter is ~2e10 steps. Bounded, answering costs about what
    // parsing does; 10x the CPU time of the same document with a known name (measured in turns,
    // least_cpu_seconds) says "bounded" whatever the machine, and the quadratic search is
    // ~1000x.
    EXPECT_LT(unknown, 10 * loaded) << "unknown name: " << unknown << " s, known name: " << loaded << " s (CPU)";
    // The message quotes at most kMaxQuotedBytes (120) of the name and lists at most 12
    // candidates of at most 120 bytes each: below 2000 bytes.
    EXPECT_LT(r.error().message.size(), 2000u) << r.error().message.size();
    EXPECT_NE(r.error().message.find("(100000 bytes)"), std::string::npos);
    EXPECT_NE(r.error().message.find("more)"), std::string::npos) << r.error().message.substr(0, 400);
}

// ---- item 6: world positions after transforms ----

TEST(FaultsLoad, TransformsBeyondTheBoundAreRefusedNamingTheObject) {
    json s = base_scene();
    s["objects"][0]["name"] = "huge ball";
    s["objects"][0]["transform"] = json::array({{{"scale", 1e12}}, {{"scale", 1e12}}, {{"scale", 1e12}}});
    auto r = load_scene_text(s.dump(), "t.json", ".");
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("t.json: /objects/0/transform: object 'huge ball' reaches 1e+36"), std::string::npos)
        << r.error().message;
    // A mesh vertex translated beyond the bound, and a box: the same check.
    s["objects"][0] = {{"type", "mesh"}, {"material", "m"}, {"positions", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}},
                       {"triangles", {{0, 1, 2}}}, {"transform", {{{"translate", {0, 1e12, 0}}}}}};
    r = load_scene_text(s.dump(), "t.json", ".");
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("beyond the supported magnitude 1e12"), std::string::npos) << r.error().message;
    // At the bound itself it loads: the check is the input numbers' bound, not a tighter one.
    s["objects"][0]["transform"] = {{{"translate", {0, 1e12 - 1, 0}}}};
    EXPECT_TRUE(load_scene_text(s.dump(), "t.json", "."));
}

// ---- item 7: one sanitised line ----

TEST(FaultsLoad, ControlCharactersInInputAreEscaped) {
    const std::string dir = test::make_temp_dir("faults_escape");
    json s = base_scene();
    s["objects"][0]["material"] = "x\x1b]0;TITLE\x07\nsecond line";
    test::write_text(dir + "/esc.json", s.dump());
    const auto r = info(dir + "/esc.json");
    expect_one_line_error(r, "esc.json");
    EXPECT_EQ(r.output.find('\x1b'), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find('\x07'), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("x\\x1b]0;TITLE\\x07\\nsecond line"), std::string::npos) << r.output;
}

TEST(FaultsLoad, EscapedNulInAKeyKeepsTheCause) {
    const std::string dir = test::make_temp_dir("faults_nulkey");
    std::string text = base_scene().dump();
    text.insert(1, "\"ob\\u0000jects\": 1, ");
    test::write_text(dir + "/nul.json", text);
    const auto r = info(dir + "/nul.json");
    expect_one_line_error(r, "nul.json");
    // The cause after the NUL reaches the terminal: "unknown key", escaped as \x00.
    EXPECT_NE(r.output.find("/ob\\x00jects: unknown key 'ob\\x00jects'"), std::string::npos) << r.output;
}

TEST(FaultsLoad, ManyCandidatesAreNotAllListed) {
    json s = base_scene();
    for (int i = 0; i < 20000; ++i) s["materials"]["m" + std::to_string(i)] = json::object();
    s["objects"][0]["material"] = "zzzzzzzz";
    auto r = load_scene_text(s.dump(), "many.json", ".");
    ASSERT_FALSE(r);
    // 149 KB with every name listed; twelve names of a few bytes fit in 400.
    EXPECT_LT(r.error().message.size(), 400u) << r.error().message;
    EXPECT_NE(r.error().message.find("and 19989 more"), std::string::npos) << r.error().message;
}

// ---- item 9: malformed OBJ data ----

TEST(FaultsLoad, MalformedObjVerticesAndIndicesAreErrorsWithLine) {
    const std::string dir = test::make_temp_dir("faults_obj");
    const std::string head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    const std::pair<const char*, std::string> cases[] = {
        {"nan", head + "v nan 0 0\nf 1 2 3\n"},      {"inf", head + "v inf 0 0\nf 1 2 3\n"},
        {"abc", head + "v a b c\nf 1 2 3\n"},        {"two", head + "v 1 2\nf 1 2 3\n"},
        {"wrap", head + "f 1 2 4294967297\n"},       {"wrap64", head + "f 1 2 18446744073709551617\n"},
    };
    for (const auto& [name, text] : cases) {
        const std::string obj = dir + "/" + name + ".obj";
        test::write_text(obj, text);
        json s = base_scene();
        s["objects"][0] = {{"type", "obj"}, {"material", "m"}, {"file", std::string(name) + ".obj"}};
        test::write_text(dir + "/" + name + ".json", s.dump());
        const auto r = info(dir + "/" + name + ".json");
        expect_one_line_error(r, std::string(name) + ".json");
        // The OBJ's own line: 4 for the bad vertex or face.
        EXPECT_NE(r.output.find(obj + ":4: "), std::string::npos) << name << ": " << r.output;
        // And the OBJ read as a scene of its own (the native importer) agrees.
        const auto direct = info(obj);
        EXPECT_EQ(direct.exit_code, 3) << name << ": " << direct.output;
        EXPECT_NE(direct.output.find(":4: "), std::string::npos) << name << ": " << direct.output;
    }
}

// ---- item 12: NUL bytes ----

TEST(FaultsLoad, RawNulAfterTheDocumentIsAnError) {
    const std::string dir = test::make_temp_dir("faults_rawnul");
    std::string text = base_scene().dump() + std::string(1, '\0') + "garbage";
    test::write_text(dir + "/s.json", text);
    const auto r = info(dir + "/s.json");
    expect_one_line_error(r, "s.json");
    EXPECT_NE(r.output.find("NUL"), std::string::npos) << r.output;
}

TEST(FaultsLoad, NulInObjPathIsAnError) {
    const std::string dir = test::make_temp_dir("faults_nulpath");
    test::write_text(dir + "/mesh.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    json s = base_scene();
    s["objects"][0] = {{"type", "obj"}, {"material", "m"}, {"file", std::string("mesh.obj\0junk", 13)}};
    test::write_text(dir + "/s.json", s.dump());
    const auto r = info(dir + "/s.json");
    expect_one_line_error(r, "s.json");
    EXPECT_NE(r.output.find("/objects/0/file: file name 'mesh.obj\\x00junk' contains a NUL byte"), std::string::npos)
        << r.output;
}

// ---- item 10 (loader side): the total triangle count is bounded before tessellating ----

TEST(FaultsLoad, TotalTrianglesAreBoundedBeforeTessellating) {
    const std::string dir = test::make_temp_dir("faults_triangles");
    json s = base_scene();
    s["objects"] = json::array();
    // Eight spheres at the largest tessellation: 268M triangles, a 1.2 KB file that exhausted
    // memory. The refusal comes before any tessellation, so in well under the ~24 s
    // info took for one such sphere: 10 s.
    for (int i = 0; i < 8; ++i) s["objects"].push_back({{"type", "sphere"}, {"material", "m"}, {"segments", 4096}, {"rings", 4096}});
    test::write_text(dir + "/eight.json", s.dump());
    const auto start = std::chrono::steady_clock::now();
    const auto r = info(dir + "/eight.json");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 10.0);
    expect_one_line_error(r, "eight.json");
    EXPECT_NE(r.output.find("268369920 triangles, more than the limit of 33554432"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("lower the spheres' segments and rings"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("bad_alloc"), std::string::npos);
}

}  // namespace
}  // namespace phongref
