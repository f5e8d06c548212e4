// Extreme inputs, generated: every reference scene with some of its numbers scaled by 10^-12 to
// 10^12, negated or zeroed, at a small size. Each variant must either be refused with one line
// naming the file, or render in all three shading modes, passes included, to finite values.
// Numbers near the loader's 1e12 bound, zero radii and sizes, lights on surfaces and
// degenerate cameras are what this reaches that the hand-written cases do not.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include <nlohmann/json.hpp>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "support.h"

namespace phongref {
namespace {

using json = nlohmann::json;

void mutate(json& j, std::mt19937& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    if (j.is_number()) {
        const double r = u(rng);
        if (r < 0.05) j = j.get<double>() * std::pow(10.0, std::uniform_int_distribution<int>(-12, 12)(rng));
        else if (r < 0.06) j = -j.get<double>();
        else if (r < 0.07) j = 0;
        return;
    }
    if (j.is_array() || j.is_object())
        for (auto& x : j) mutate(x, rng);
}

bool all_finite(const Image& image) {
    return std::all_of(image.data(), image.data() + image.size(), [](float v) { return std::isfinite(v); });
}

TEST(Robustness, MutatedReferenceScenesAreRefusedInOneLineOrRenderFinite) {
    const std::string dir = test::source_dir() + "/reference_scenes";
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.path().extension() == ".json") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    ASSERT_EQ(files.size(), 28u);
    std::mt19937 rng(20261214);
    int rendered = 0, refused = 0;
    for (int iteration = 0; iteration < 400; ++iteration) {
        const std::string& file = files[size_t(iteration) % files.size()];
        json j = json::parse(test::read_text(file));
        mutate(j, rng);
        j["image"] = {{"width", 40}, {"height", 30}};
        const std::string text = j.dump();
        auto scene = load_scene_text(text, file, dir);
        if (!scene) {
            ++refused;
            ASSERT_EQ(scene.error().message.rfind(file + ":", 0), 0u) << scene.error().message;
            ASSERT_EQ(scene.error().message.find('\n'), std::string::npos) << scene.error().message;
            continue;
        }
        ++rendered;
        for (ShadingMode mode : {ShadingMode::phong, ShadingMode::gouraud, ShadingMode::flat}) {
            RenderOptions o;
            o.shading = mode;
            o.per_light = true;
            const RenderResult r = render(*scene, o);
            ASSERT_TRUE(all_finite(r.color)) << text;
            ASSERT_TRUE(all_finite(r.passes.diffuse) && all_finite(r.passes.specular) && all_finite(r.passes.normal))
                << text;
        }
    }
    std::printf("%d variants rendered, %d refused\n", rendered, refused);
    // Most variants change a few numbers harmlessly; some are refused (negative colours, a
    // camera whose up is parallel to the view, ...). Both must have happened for the test to
    // have tested anything: measured 280 rendered, 120 refused.
    EXPECT_GT(rendered, 100);
    EXPECT_GT(refused, 20);
}

}  // namespace
}  // namespace phongref
