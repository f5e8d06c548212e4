// The stiff cases of reference_scenes/stiff/ through the existing exporters and the real external
// renderers (POV-Ray 3.7, Blender 3.4 Cycles in exact mode), measured against the same
// long-double evaluation as tests/stability_test.cpp (tests/stability_reference.h). This records
// where each external renderer breaks (docs/stability.md): information for users, not a failure
// of phongref. What is asserted is only what must hold whatever their arithmetic: each case
// exports, each renderer runs and returns an image of the scene's size. The measured errors are
// printed as STABILITY| rows for scripts/stability_table.sh.
// If POV-Ray or Blender is missing these tests FAIL: run the README's set-up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "blender/blender_export.h"
#include "crossval/blender_runner.h"
#include "crossval/povray_runner.h"
#include "povray/povray_export.h"
#include "stability_reference.h"
#include "support.h"

namespace phongref {
namespace {

using namespace stiff;

std::vector<std::string> stiff_names() {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(stiff_dir()))
        if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
    std::sort(names.begin(), names.end());
    return names;
}

// The colour of every pixel of the reference, and whether the pixel is compared: covered, and
// not within `ring` pixels of a pixel where the reference sees another object or nothing (the
// external renderers put edges within a pixel of phongref's, tessellated spheres within the
// silhouette allowance of stability_reference.h).
struct RefImage {
    std::vector<std::array<ld, 3>> colour;
    std::vector<char> compared;
    ld peak = 0;
};

RefImage reference_image(const Scene& s, int ring) {
    const RefScene rs = ref_scene(s);
    const int W = s.camera.width, H = s.camera.height;
    RefImage r;
    r.colour.resize(size_t(W) * H);
    r.compared.assign(size_t(W) * H, 0);
    std::vector<int> object(size_t(W) * H, -1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const L3 d = ray_dir(rs.cam, x + ld(0.5), y + ld(0.5));
            const RefHit hit = trace(rs, rs.cam.eye, d);
            if (!hit.hit) continue;
            object[size_t(y) * W + x] = hit.object;
            const Material& m = s.materials[size_t(s.objects[size_t(hit.object)].material)];
            L3 n = normal_at(rs, hit.object, hit.triangle, hit.p);
            if (dot(n, -d) < 0) n = -n;
            r.colour[size_t(y) * W + x] = shade(s, m, hit.p, n, -d).color();
        }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int o = object[size_t(y) * W + x];
            bool keep = o >= 0;
            for (int dy = -ring; keep && dy <= ring; ++dy)
                for (int dx = -ring; keep && dx <= ring; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx >= 0 && yy >= 0 && xx < W && yy < H && object[size_t(yy) * W + xx] != o) keep = false;
                }
            r.compared[size_t(y) * W + x] = keep;
            if (keep)
                for (ld c : r.colour[size_t(y) * W + x]) r.peak = std::max(r.peak, std::abs(c));
        }
    return r;
}

// Largest and 99th-percentile absolute colour error over the compared pixels, in the table's row
// format (Measured's fields: compared, peak, max_abs; worst_ratio holds the 99th percentile over
// the peak, since an external renderer has no error model here to form a tolerance from).
Measured measure(const RefImage& ref, const Image& im) {
    Measured m;
    std::vector<ld> errors;
    bool finite = true;
    for (size_t i = 0; i < ref.colour.size(); ++i) {
        if (!ref.compared[i]) continue;
        ++m.compared;
        for (int c = 0; c < 3; ++c) {
            const float v = im.data()[3 * i + c];
            finite = finite && std::isfinite(v);
            const ld e = std::abs(ld(v) - ref.colour[i][c]);
            errors.push_back(e);
            m.max_abs = std::max(m.max_abs, e);
        }
    }
    m.peak = ref.peak;
    if (!errors.empty()) {
        std::nth_element(errors.begin(), errors.begin() + errors.size() * 99 / 100, errors.end());
        m.worst_ratio = ref.peak > 0 ? errors[errors.size() * 99 / 100] / ref.peak : 0;
    }
    if (!finite) m.failures = 1;
    return m;
}

int ring_for(const Scene& s) { return silhouette_pixels(s, ref_scene(s)); }

TEST(StabilityExternal, PovrayRendersEveryStiffCase) {
    ASSERT_TRUE(find_povray()) << "POV-Ray 3.7 is needed: run the README's set-up";
    const std::vector<std::string> names = stiff_names();
    ASSERT_GE(names.size(), 24u);  // the 24 cases of docs/stability.md: fewer means some were lost
    std::vector<PovrayBatchItem> items;
    std::vector<RefImage> refs;
    std::vector<Scene> scenes;
    for (const std::string& n : names) {
        const Scene s = load_stiff(n);
        // Exact spheres and polygons where the scene has only those (as the analytic mode), the
        // rasteriser's triangles (mesh2) otherwise. Exposure maps the reference's peak to 0.9 of
        // the 16-bit PNG's range, so that nothing clips and quantisation is 1/65535 of the peak.
        RefImage ref = reference_image(s, has_only_spheres_and_planes(s) ? 1 : ring_for(s));
        PovrayOptions o;
        o.analytic = has_only_spheres_and_planes(s);
        o.exposure = ref.peak > 0 ? double(0.9L / ref.peak) : 1.0;
        auto e = export_povray(s, o);
        ASSERT_TRUE(e) << n << ": " << e.error().message;
        std::string safe = n;
        for (char& c : safe)
            if (!isalnum(static_cast<unsigned char>(c))) c = '_';
        items.push_back({*e, safe, "", ""});
        refs.push_back(std::move(ref));
        scenes.push_back(s);
    }
    const auto runs = run_povray_batch(items);
    ASSERT_EQ(runs.size(), items.size());
    for (size_t i = 0; i < runs.size(); ++i) {
        ASSERT_TRUE(runs[i]) << names[i] << ": " << runs[i].error().message;
        ASSERT_EQ(runs[i]->image.width(), scenes[i].camera.width) << names[i];
        ASSERT_EQ(runs[i]->image.height(), scenes[i].camera.height) << names[i];
        const Measured m = measure(refs[i], runs[i]->image);
        EXPECT_EQ(m.failures, 0) << names[i] << ": POV-Ray's image has a non-finite value";
        std::string note = items[i].exported.notes.empty() ? "" : items[i].exported.notes.front();
        if (runs[i]->saturated_samples > 0) note = std::to_string(runs[i]->saturated_samples) + " samples clipped; " + note;
        print_row(names[i], items[i].exported.passes.size() > 1 ? "povray (passes)" : "povray", m, note.substr(0, 160));
    }
}

TEST(StabilityExternal, CyclesExactModeRendersEveryStiffCase) {
    ASSERT_TRUE(find_blender()) << "Blender 3.4 is needed: run `bash scripts/bootstrap.sh test`";
    const std::vector<std::string> names = stiff_names();
    ASSERT_GE(names.size(), 24u);
    BlenderBatch batch;
    std::vector<RefImage> refs;
    std::vector<Scene> scenes;
    for (const std::string& n : names) {
        const Scene s = load_stiff(n);
        auto e = export_blender(s, {.mode = BlenderMode::exact});
        ASSERT_TRUE(e) << n << ": " << e.error().message;
        std::string safe = n;
        for (char& c : safe)
            if (!isalnum(static_cast<unsigned char>(c))) c = '_';
        batch.scripts.push_back({safe, e->script, "", ""});
        batch.jobs.push_back({safe, "all", -1, 1, ""});
        refs.push_back(reference_image(s, has_only_spheres_and_planes(s) ? 1 : ring_for(s)));
        scenes.push_back(s);
    }
    // Two threads: the machine's cores; the images are 64 x 64 at one sample.
    BlenderRunOptions o;
    o.threads = 2;
    auto run = run_blender_batch(batch, o);
    ASSERT_TRUE(run) << run.error().message;
    ASSERT_EQ(run->jobs.size(), batch.jobs.size());
    for (size_t i = 0; i < run->jobs.size(); ++i) {
        const BlenderJobResult& j = run->jobs[i];
        ASSERT_TRUE(j.error.empty()) << names[i] << ": " << j.error;
        ASSERT_EQ(j.image.width(), scenes[i].camera.width) << names[i];
        ASSERT_EQ(j.image.height(), scenes[i].camera.height) << names[i];
        const Measured m = measure(refs[i], j.image);
        print_row(names[i], "cycles exact", m, m.failures ? "non-finite values" : "");
    }
    std::printf("Blender process %.1f s\n", run->wall_seconds);
}

}  // namespace
}  // namespace phongref
