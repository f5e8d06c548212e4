// The loading goal (bench/README.md): a scene with 10^6 materials (siblings in one JSON object) loads in
// under 2 s. The duplicate-key check made loading quadratic in sibling keys (80k materials took
// 55 s, 10^6 did not finish in 120 s); it is now a hash set per open object. Beside it 10^5
// objects, and an unknown 100k-character material name among 10^5 materials (the "did you mean"
// search, 18.7 s before). bench/README.md has the command and the last figures.
#include <benchmark/benchmark.h>

#include <string>

#include "scene/load_scene.h"

namespace {

using namespace phongref;

const char* kHead = R"({"image": {"width": 8, "height": 8}, "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_y": 40},)";

std::string many_materials(size_t n) {
    std::string text = std::string(kHead) + "\"materials\": {";
    for (size_t i = 0; i < n; ++i) text += (i ? ",\"m" : "\"m") + std::to_string(i) + "\":{\"kd\":[0.5,0.5,0.5],\"ks\":0.2}";
    return text + "}, \"objects\": [{\"type\": \"sphere\", \"material\": \"m" + std::to_string(n - 1) + "\"}]}";
}

std::string many_objects(size_t n) {
    std::string text = std::string(kHead) + "\"materials\": {\"a\": {}, \"b\": {}}, \"objects\": [";
    for (size_t i = 0; i < n; ++i) text += std::string(i ? "," : "") + "{\"type\":\"sphere\",\"material\":\"" + (i % 2 ? "a" : "b") + "\"}";
    return text + "]}";
}

void load(benchmark::State& state, const std::string& text, bool expect_ok) {
    for (auto _ : state) {
        auto s = load_scene_text(text, "bench.json", ".");
        if (bool(s) != expect_ok) state.SkipWithError(s ? "loaded" : s.error().message.c_str());
        benchmark::DoNotOptimize(s);
    }
    state.counters["bytes"] = double(text.size());
}

void BM_Load1MMaterials(benchmark::State& state) {
    static const std::string text = many_materials(1000000);
    load(state, text, true);
}
void BM_Load100kObjects(benchmark::State& state) {
    static const std::string text = many_objects(100000);
    load(state, text, true);
}
void BM_UnknownLongName(benchmark::State& state) {
    static const std::string text = [] {
        std::string t = many_materials(100000);
        const std::string last = "\"material\": \"m99999\"";
        t.replace(t.rfind(last), last.size(), "\"material\": \"" + std::string(100000, 'm') + "\"");
        return t;
    }();
    load(state, text, false);
}

BENCHMARK(BM_Load1MMaterials)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Load100kObjects)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_UnknownLongName)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
