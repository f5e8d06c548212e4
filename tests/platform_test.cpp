// src/base/platform.h on the machine the test runs on (x86-64 and aarch64 alike): workers flush
// denormals, measured by arithmetic rather than by reading the mode register back; an image with
// denormal-producing terms is the same bits whatever mode the caller runs in; the shuffles pick
// the lanes their indices name.
// Not for: the pool's scheduling (tests/parallel_test.cpp).
#include <gtest/gtest.h>

#include <atomic>
#include <bit>
#include <cstdint>

#include "base/platform.h"
#include "base/parallel.h"
#include "raster/render.h"
#include "scene/load_scene.h"
#include "shading/simd.h"
#include "support.h"

namespace phongref {
namespace {

// FTZ: half the smallest normal float is a denormal result, flushed to 0. DAZ: the smallest
// denormal (bit pattern 1, 2^-149) times 2^100 is 2^-49 unless the input is read as 0.
// volatile: the compiler must not fold the arithmetic at compile time, in round-to-nearest
// without the mode.
bool results_flushed() {
    volatile float min_normal = 1.17549435e-38f, half = 0.5f;
    return min_normal * half == 0.0f;
}
bool inputs_flushed() {
    volatile float denormal = std::bit_cast<float>(uint32_t(1)), big = 0x1p100f;
    return denormal * big == 0.0f;
}

TEST(Platform, EveryWorkerFlushesDenormalsAndTheCallerKeepsItsMode) {
    if (!kFlushesDenormals) GTEST_SKIP() << "this target has no denormal flushing (src/base/platform.h)";
    const FloatMode saved = float_mode();
    flush_denormals(false);
    ASSERT_FALSE(results_flushed());  // the arithmetic above tells the two modes apart
    ASSERT_FALSE(inputs_flushed());
    std::atomic<int> both{0};
    parallel_for(64, 3, [&](int, int) {
        if (results_flushed() && inputs_flushed()) both.fetch_add(1);
    });
    EXPECT_EQ(both.load(), 64);  // every item, on whichever of the 3 workers ran it
    EXPECT_FALSE(results_flushed());
    EXPECT_FALSE(inputs_flushed());
    flush_denormals(true);
    EXPECT_TRUE(results_flushed());
    EXPECT_TRUE(inputs_flushed());
    set_float_mode(saved);
}

// reference_scenes/stiff/attenuation_1e12.json: att = 1e-12 / (1 + d + d^2) times a specular
// power puts a light's att·S below 2^-126 on part of the ground, which the kernels flush before
// ks·Ls (up to 4e11) scales it back into view (docs/stability.md). With the workers left in the
// caller's mode, 135 pixels of its specular pass change when the caller keeps denormals
// (measured on x86-64 with the flush taken out of parallel.cpp's work_on); the colour does not,
// its ambient and diffuse terms swamp 5e-27.
Scene denormal_scene() {
    auto s = load_scene_file(test::source_dir() + "/reference_scenes/stiff/attenuation_1e12.json");
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? s.value() : Scene{};
}

TEST(Platform, ImagesDoNotDependOnTheCallersFloatMode) {
    const Scene scene = denormal_scene();
    RenderOptions o;
    o.per_light = true;
    const FloatMode saved = float_mode();
    for (int threads : {1, 2}) {
        o.threads = threads;
        flush_denormals(true);
        const RenderResult flushed = render(scene, o);
        flush_denormals(false);
        const RenderResult kept = render(scene, o);
        EXPECT_TRUE(flushed.color == kept.color) << threads << " threads";
        EXPECT_TRUE(flushed.passes.specular_light[0] == kept.passes.specular_light[0]) << threads << " threads";
    }
    set_float_mode(saved);
}

TEST(Platform, ShufflePicksTheLanesItsIndicesName) {
    f32x16 a, b;
    for (int i = 0; i < 16; ++i) a[i] = float(i), b[i] = float(100 + i);
    const f32x16 v = shuffle<0, 16, 1, 17, 15, 31, 2, 18, 30, 3, 4, 5, 6, 7, 8, 9>(a, b);
    const float expected[16] = {0, 100, 1, 101, 15, 115, 2, 102, 114, 3, 4, 5, 6, 7, 8, 9};
    for (int i = 0; i < 16; ++i) EXPECT_EQ(v[i], expected[i]) << "lane " << i;
}

}  // namespace
}  // namespace phongref
