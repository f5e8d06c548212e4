// The Blender exporter and runner: what the script contains for hand-checked scenes (camera
// matrix, lights, powers, triangles), that hostile scene text stays inside its Python literals
// (checked in Blender itself: the names come back byte for byte and nothing else runs), and that
// the runner reports a missing Blender, a failing script and a time-out clearly.
// Blender really runs; if it is missing the Blender tests FAIL (run `bash scripts/bootstrap.sh test`).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <regex>

#include "blender/blender_export.h"
#include "crossval/blender_runner.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "support.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSetUp = "Blender 3.4 is needed for these tests: run `bash scripts/bootstrap.sh test`";

Scene load_reference(const std::string& name) {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/" + name);
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? *s : Scene{};
}

std::string export_text(const Scene& s, BlenderMode mode = BlenderMode::physical) {
    BlenderOptions o;
    o.mode = mode;
    auto e = export_blender(s, o);
    if (!e) ADD_FAILURE() << e.error().message;
    return e ? e->script : std::string{};
}

TEST(BlenderExport, NumbersAreShortestRoundTrip) {
    EXPECT_EQ(py_number(0.1), "0.1");
    EXPECT_EQ(py_number(0.1f), "0.1");  // the float's shortest form, which Blender reads back to the same float
    EXPECT_EQ(py_number(1.0), "1.0");   // never a bare int
    EXPECT_EQ(py_number(-0.0), "0.0");
    EXPECT_EQ(py_number(1e-30), "1e-30");
    EXPECT_EQ(std::strtod(py_number(2.0 / 3.0).c_str(), nullptr), 2.0 / 3.0);
}

TEST(BlenderExport, PythonStringKeepsOnlySafeBytes) {
    const std::string evil = "a'b\"c\\d\ne\"\"\"f\x01\xc3\xa9');import os;os.system('x')#";
    const std::string lit = python_string(evil);
    const std::string prefix = "b'", suffix = "'.decode('utf-8', 'replace')";
    ASSERT_EQ(lit.substr(0, prefix.size()), prefix);
    ASSERT_EQ(lit.substr(lit.size() - suffix.size()), suffix);
    const std::string body = lit.substr(prefix.size(), lit.size() - prefix.size() - suffix.size());
    for (size_t i = 0; i < body.size(); ++i) {
        const unsigned char c = body[i];
        EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "byte " << int(c) << " at " << i;
        EXPECT_NE(c, '\'') << "an unescaped quote would end the literal, at " << i;
        if (c == '\\') {  // the only escape written is \xNN
            ASSERT_LT(i + 3, body.size());
            EXPECT_EQ(body[i + 1], 'x');
            i += 3;
        }
    }
    EXPECT_EQ(python_string("plain"), "b'plain'.decode('utf-8', 'replace')");
    EXPECT_EQ(python_string("a'b"), "b'a\\x27b'.decode('utf-8', 'replace')");
}

// lambert_sphere: eye (0, 0, 4) looking at the origin, 256x256, fov_y 45 -> horizontal 45 degrees.
TEST(BlenderExport, CameraIsTheLookAtFrame) {
    const std::string py = export_text(load_reference("lambert_sphere.json"));
    EXPECT_NE(py.find("'matrix': ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 4.0), (0.0, 0.0, 0.0, 1.0))"),
              std::string::npos);
    EXPECT_NE(py.find("'type': 'perspective', 'angle': 0.7853981633974483"), std::string::npos);  // pi / 4
    EXPECT_NE(py.find("'near': 0.1, 'far': 100.0"), std::string::npos);
    EXPECT_NE(py.find("'width': 256,"), std::string::npos);
}

TEST(BlenderExport, OrthographicScaleIsTheViewWidth) {
    const Scene s = load_reference("orthographic_box.json");
    const auto& o = std::get<OrthographicCamera>(s.camera.projection);
    const std::string py = export_text(s);
    EXPECT_NE(py.find("'type': 'orthographic', 'ortho_scale': " + py_number(o.height * s.camera.width / s.camera.height)),
              std::string::npos);
}

TEST(BlenderExport, LightsCarryTheModelsParameters) {
    const std::string spot = export_text(load_reference("spot_light.json"));
    EXPECT_NE(spot.find("'type': 'spot', 'position': (0.0, 3.0, 0.0), 'attenuation': (1.0, 0.0, 0.0), 'direction': "
                        "(0.0, -1.0, 0.0), 'cutoff': 0.5235987755982988"),
              std::string::npos);
    EXPECT_NE(spot.find("'exponent': 8.0, 'exponent_extra': 7.0"), std::string::npos);
    const std::string att = export_text(load_reference("attenuation_combined.json"));
    EXPECT_NE(att.find("'attenuation': ("), std::string::npos);
    // The power constants the docs derive.
    EXPECT_NE(spot.find("POINT_POWER = 4.0 * PI * PI"), std::string::npos);
    EXPECT_NE(spot.find("SUN_STRENGTH = PI"), std::string::npos);
}

std::string quoted_after(const std::string& py, const std::string& key) {
    const size_t start = py.find(key);
    if (start == std::string::npos) return {};
    const size_t open = py.find('\'', start + key.size());
    return py.substr(open + 1, py.find('\'', open + 1) - open - 1);
}

// The mesh arrays are the rasteriser's own float32 bits and triangle indices, exactly.
TEST(BlenderExport, MeshesAreTheRasterisersTriangles) {
    const Scene s = load_reference("obj_mesh.json");
    const std::string py = export_text(s);
    const auto meshes = tessellate(s);
    ASSERT_EQ(meshes.size(), 1u);
    const auto triangles = test::decode_base64_words(quoted_after(py, "'triangles': ints("));
    ASSERT_EQ(triangles.size(), 3 * meshes[0].triangles.size());
    for (size_t t = 0; t < meshes[0].triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) ASSERT_EQ(triangles[3 * t + size_t(k)], uint32_t(meshes[0].triangles[t][size_t(k)])) << t;
    const auto positions = test::decode_base64_words(quoted_after(py, "'positions': floats("));
    const auto normals = test::decode_base64_words(quoted_after(py, "'normals': floats("));
    ASSERT_EQ(positions.size(), 3 * meshes[0].positions.size());
    ASSERT_EQ(normals.size(), 3 * meshes[0].normals.size());
    for (size_t i = 0; i < meshes[0].positions.size(); ++i) {
        const Vec3 p = meshes[0].positions[i], n = meshes[0].normals[i];
        const float expected[6] = {p.x, p.y, p.z, n.x, n.y, n.z};
        for (int k = 0; k < 6; ++k) {
            float got;
            const uint32_t bits = k < 3 ? positions[3 * i + size_t(k)] : normals[3 * i + size_t(k - 3)];
            std::memcpy(&got, &bits, 4);
            ASSERT_EQ(got, expected[k]) << "vertex " << i << " component " << k;
        }
    }
}

TEST(BlenderExport, FlatShadingIsSubstitutedWithANote) {
    auto e = export_blender(load_reference("shading_flat.json"));
    ASSERT_TRUE(e);
    ASSERT_FALSE(e->notes.empty());
    EXPECT_NE(e->notes[0].find("Phong shading"), std::string::npos);
}

TEST(BlenderExport, ScriptFileIsWrittenWhole) {
    const std::string dir = test::make_temp_dir("blender-export");
    const std::string out = dir + "/scene.py";
    ASSERT_TRUE(export_scene_blender(load_reference("lambert_sphere.json"), out));
    EXPECT_EQ(test::read_text(out), export_text(load_reference("lambert_sphere.json")));
    for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "scene.py");  // no temp file left
    EXPECT_FALSE(export_scene_blender(load_reference("lambert_sphere.json"), dir + "/missing/scene.py"));
}

// Hostile names and description: Blender builds the scene, and the names it holds are the
// scene's bytes (Blender truncates names to 63 bytes, so they are kept short); a marker file the
// injected code would create never appears.
TEST(BlenderExport, HostileNamesStayInsideTheirLiterals) {
    ASSERT_TRUE(find_blender()) << kSetUp;
    const std::string dir = test::make_temp_dir("blender-quoting");
    const std::string marker = dir + "/INJECTED";
    const std::string inject = "\nopen('" + marker + "','w')\n";
    Scene s = load_reference("lambert_sphere.json");
    s.description = "d\"\"\"" + inject + "'''\\";
    s.objects[0].name = "o'\"\\\n\"\"\"x";
    s.materials[0].name = "m\\'" + std::string("\xc3\xa9");
    s.lights[0].name = "l\"\"\");#";
    for (BlenderMode mode : {BlenderMode::physical, BlenderMode::exact}) {
        BlenderOptions o;
        o.mode = mode;
        const std::string script = dir + "/scene_" + to_string(mode) + ".py";
        ASSERT_TRUE(export_scene_blender(s, script, o));
        const std::string check = dir + "/check.py";
        const std::string names = dir + "/names_" + to_string(mode) + ".json";
        test::write_text(check,
                         "import bpy, json, runpy, sys\n"
                         "script, out = sys.argv[sys.argv.index('--') + 1:]\n"
                         "g = runpy.run_path(script, run_name='phongref_job')\n"
                         "g['build']('all', -1)\n"
                         "json.dump({'description': g['SCENE']['description'],\n"
                         "           'objects': sorted(o.name for o in bpy.data.objects),\n"
                         "           'materials': sorted(m.name for m in bpy.data.materials)}, open(out, 'w'))\n");
        auto blender = find_blender();
        ASSERT_TRUE(blender) << blender.error().message;
        const auto r = test::run("cd '" + dir + "' && HOME='" + dir + "' '" + *blender +
                                 "' -b --factory-startup -noaudio --python-exit-code 1 --python check.py -- '" + script +
                                 "' '" + names + "' 2>&1");
        ASSERT_EQ(r.exit_code, 0) << r.output;
        const auto j = nlohmann::json::parse(test::read_text(names));
        EXPECT_EQ(j["description"].get<std::string>(), s.description);
        const auto objects = j["objects"].get<std::vector<std::string>>();
        EXPECT_NE(std::find(objects.begin(), objects.end(), s.objects[0].name), objects.end()) << j.dump();
        if (mode == BlenderMode::physical) {
            EXPECT_NE(std::find(objects.begin(), objects.end(), s.lights[0].name + ".diffuse"), objects.end()) << j.dump();
        }
        const auto materials = j["materials"].get<std::vector<std::string>>();
        EXPECT_NE(std::find(materials.begin(), materials.end(), s.materials[0].name), materials.end()) << j.dump();
        EXPECT_FALSE(fs::exists(marker)) << "scene text ran as code";
    }
}

TEST(BlenderRunner, MissingBlenderSaysHowToInstall) {
    const char* old = std::getenv("PATH");
    const std::string saved = old ? old : "";
    setenv("PATH", "/nonexistent", 1);
    auto found = find_blender();
    BlenderBatch batch;
    auto run = run_blender_batch(batch);
    setenv("PATH", saved.c_str(), 1);
    ASSERT_FALSE(found);
    EXPECT_NE(found.error().message.find("bash scripts/bootstrap.sh test"), std::string::npos) << found.error().message;
    ASSERT_FALSE(run);
    EXPECT_NE(run.error().message.find("not found"), std::string::npos);
}

// One batch: a good job, then a script that raises. The failing job's error names it and quotes
// the exception (the whole traceback is in the log); the good job's image was still written and read.
TEST(BlenderRunner, FailingScriptIsReportedWithItsOutput) {
    ASSERT_TRUE(find_blender()) << kSetUp;
    BlenderBatch batch;
    batch.scripts.push_back({"good", export_text(load_reference("lambert_sphere.json"), BlenderMode::exact), "", ""});
    batch.scripts.push_back({"bad", "def run(output, samples, pass_name, light):\n    raise RuntimeError('deliberate failure 1234')\n", "", ""});
    batch.jobs.push_back({"good", "coverage", -1, 1, ""});
    batch.jobs.push_back({"bad", "all", -1, 1, ""});
    BlenderRunOptions o;
    o.work_dir = test::make_temp_dir("blender-fail");
    auto r = run_blender_batch(batch, o);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->jobs.size(), 2u);
    EXPECT_TRUE(r->jobs[0].error.empty()) << r->jobs[0].error;
    EXPECT_EQ(r->jobs[0].image.width(), 256);
    EXPECT_TRUE(fs::exists(o.work_dir + "/good.coverage.exr"));
    EXPECT_NE(r->jobs[1].error.find("deliberate failure 1234"), std::string::npos) << r->jobs[1].error;
    EXPECT_NE(r->jobs[1].error.find("job 1 (bad --pass all)"), std::string::npos) << r->jobs[1].error;
    EXPECT_NE(r->log.find("Traceback"), std::string::npos) << r->log;
    // Unsafe names are refused before Blender starts.
    batch.scripts[1].name = "../bad";
    auto unsafe = run_blender_batch(batch, o);
    ASSERT_FALSE(unsafe);
    EXPECT_NE(unsafe.error().message.find("not a safe file name"), std::string::npos);
}

// A scene that hangs past its time limit, and one whose Blender is killed by a signal, fail by
// themselves: Blender is killed, the scene's job says why, and a new process renders the scenes
// after it (here a real one, whose image must still come back).
TEST(BlenderRunner, HungOrKilledSceneFailsAloneAndTheRestRenders) {
    ASSERT_TRUE(find_blender()) << kSetUp;
    const std::string good = export_text(load_reference("lambert_sphere.json"), BlenderMode::exact);
    struct Case {
        const char* name;
        const char* script;
        const char* expected;
    };
    for (const Case& c : {Case{"slow", "import time\ndef run(output, samples, pass_name, light):\n    time.sleep(120)\n", "timed out"},
                          Case{"crash", "import os, signal\ndef run(output, samples, pass_name, light):\n    os.kill(os.getpid(), signal.SIGKILL)\n",
                               "killed by signal 9"}}) {
        BlenderBatch batch;
        batch.scripts.push_back({c.name, c.script, "", ""});
        batch.scripts.push_back({"good", good, "", ""});
        batch.jobs.push_back({c.name, "all", -1, 1, ""});
        batch.jobs.push_back({"good", "coverage", -1, 1, ""});
        BlenderRunOptions o;
        // Blender's start-up is ~2-6 s here; the hang is 120 s: 20 s tells them apart under load.
        o.timeout_seconds = 20;
        std::vector<size_t> done;
        o.on_job_done = [&](size_t i) { done.push_back(i); };
        auto r = run_blender_batch(batch, o);
        ASSERT_TRUE(r) << r.error().message;
        ASSERT_EQ(r->jobs.size(), 2u);
        EXPECT_NE(r->jobs[0].error.find(c.expected), std::string::npos) << r->jobs[0].error;
        EXPECT_NE(r->jobs[0].error.find(std::string("job 0 (") + c.name), std::string::npos) << r->jobs[0].error;
        EXPECT_TRUE(r->jobs[1].error.empty()) << r->jobs[1].error;
        EXPECT_EQ(r->jobs[1].image.width(), 256);
        EXPECT_EQ(done, (std::vector<size_t>{0, 1}));
        EXPECT_LT(r->wall_seconds, 100) << "the hung job was not stopped at its limit";
    }
}

// A spot cone of 1e-3 degrees (reference_scenes/stiff/spot_cutoff_1e-3): exact mode must light
// the disc the rasteriser lights. The script once tested -l.s >= cos(cutoff) in Cycles' float,
// where cos(1e-3 degrees) = 1 - 1.5e-10 is 1.0f, so every pixel of the view was lit (4096 of 4096);
// it now tests the chord |l + s|^2 <= 4 sin^2(cutoff / 2) as the kernels do (phong.h).
TEST(BlenderExport, TinySpotConeLightsTheDiscTheRasteriserLights) {
    ASSERT_TRUE(find_blender()) << kSetUp;
    const Scene s = load_reference("stiff/spot_cutoff_1e-3.json");
    BlenderBatch batch;
    batch.scripts.push_back({"tiny_cone", export_text(s, BlenderMode::exact), "", ""});
    batch.jobs.push_back({"tiny_cone", "diffuse", -1, 1, ""});
    BlenderRunOptions o;
    o.threads = 2;  // the machine's cores; 64 x 64 at one sample
    auto run = run_blender_batch(batch, o);
    ASSERT_TRUE(run) << run.error().message;
    ASSERT_TRUE(run->jobs[0].error.empty()) << run->jobs[0].error;
    const Image& cycles = run->jobs[0].image;
    RenderOptions ro;
    ro.passes = true;
    const Image& raster = render(s, ro).passes.diffuse;
    ASSERT_EQ(cycles.width(), 64);
    ASSERT_EQ(cycles.height(), 64);
    // The lit disc, independently: the light is 1 above the plane, so its radius is tan(1e-3
    // degrees); the camera 0.5 above the disc's centre sees 2 * 0.5 * tan(fov_y / 2) over 64 rows.
    const double deg = 3.14159265358979323846 / 180;
    const double pixel = std::tan(0.0115 / 2 * deg) / 64, radius_px = std::tan(0.001 * deg) / pixel;  // ~11.1
    auto lit = [](const Image& im, int x, int y) { return im.at(x, y, 0) > 0; };
    int cycles_lit = 0, raster_lit = 0, disagree = 0, cycles_wrong = 0, raster_wrong = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            cycles_lit += lit(cycles, x, y);
            raster_lit += lit(raster, x, y);
            disagree += lit(cycles, x, y) != lit(raster, x, y);
            // Away from the edge both must say what the geometry says; within half a pixel of
            // it, a pixel centre's float position (~1e-7 relative) may fall either side.
            const double r = std::hypot(x + 0.5 - 32, y + 0.5 - 32);
            if (std::abs(r - radius_px) < 0.5) continue;
            cycles_wrong += lit(cycles, x, y) != (r < radius_px);
            raster_wrong += lit(raster, x, y) != (r < radius_px);
        }
    EXPECT_EQ(cycles_wrong, 0) << "Cycles lit " << cycles_lit << " pixels";
    EXPECT_EQ(raster_wrong, 0) << "the rasteriser lit " << raster_lit << " pixels";
    // pi 11.1^2 ~ 389 pixels, give or take the edge ring (2 pi 11.1 ~ 70 pixels). The two renderers
    // may differ only where a pixel centre lies within rounding of the edge: Cycles' float hit
    // point on the 4-unit plane carries ~2 * 2^-24 = 1.2e-7 (0.08 px), which moved 4 pixels here
    // (docs/stability.md); 10 leaves room for a Cycles build that rounds otherwise, and is far
    // below the 3700 the cosine test got wrong.
    EXPECT_NEAR(raster_lit, 3.14159265358979323846 * radius_px * radius_px, 2 * 3.14159265358979323846 * radius_px);
    EXPECT_LE(disagree, 10) << "Cycles lit " << cycles_lit << " pixels, the rasteriser " << raster_lit;
}

// The script's own command line (as `phongref export --to blender` users run it), and the images
// of one process's jobs: exact and coverage renders of the same scene agree where they must.
TEST(BlenderRunner, StandaloneScriptRendersFromItsCommandLine) {
    ASSERT_TRUE(find_blender()) << kSetUp;
    const std::string dir = test::make_temp_dir("blender-standalone");
    ASSERT_TRUE(export_scene_blender(load_reference("lambert_sphere.json"), dir + "/scene.py"));
    const std::string base = "cd '" + dir + "' && HOME='" + dir + "' '" + *find_blender() + "'";
    std::string cmd = base;
    for (const std::string& a : blender_arguments("scene.py", {"--output", dir + "/out.exr", "--samples", "1", "--pass", "diffuse"}))
        cmd += " '" + a + "'";
    const auto r = test::run(cmd + " 2>&1");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    auto image = read_image(dir + "/out.exr");
    ASSERT_TRUE(image) << image.error().message;
    ASSERT_EQ(image->width(), 256);
    ASSERT_EQ(image->height(), 256);
    // The physical diffuse pass is phongref's diffuse pass (the power mapping is exact for a sun).
    RenderOptions ro;
    ro.passes = true;
    const RenderResult pr = render(load_reference("lambert_sphere.json"), ro);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(image->at(128, 128, c), pr.passes.diffuse.at(128, 128, c), 1e-4);
    // A bad argument fails with argparse's message and a non-zero exit.
    const auto bad = test::run(base + " -b --factory-startup -noaudio --python-exit-code 1 --python scene.py -- --pass nonsense 2>&1");
    EXPECT_NE(bad.exit_code, 0) << bad.output;
    EXPECT_NE(bad.output.find("invalid choice"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace phongref
