// The rasteriser's per-frame buffers are the caller's (RenderContext, raster/render.h): a
// context holds them between frames and gives them up when it goes, a render without one keeps
// nothing, and which buffers a frame is drawn with never changes its bits.
// Not for: what the images hold (render_test.cpp) or how fast reuse is (bench/).
#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>
#include <thread>

#include "raster/render.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"
#include "support.h"

namespace phongref {
namespace {

// A lit sphere over a ground plane, small enough (w x h floats) that every buffer stays under the
// 2 MiB above which the huge-page allocator keeps freed blocks for its thread (huge_pages.h):
// the heap's own count then sees every byte a frame keeps.
Scene sphere_scene(int w, int h, int segments) {
    const std::string json = R"({"image": {"width": )" + std::to_string(w) + R"(, "height": )" + std::to_string(h) + R"(},
      "camera": {"type": "perspective", "eye": [0, 1, 5], "target": [0, 0, 0], "fov_y": 40, "near": 0.5, "far": 50},
      "lights": [{"type": "point", "position": [3, 4, 5], "Ld": [1, 1, 1], "Ls": [1, 1, 1]},
                 {"type": "directional", "direction": [-1, -1, -1], "Ld": [0.3, 0.3, 0.3], "Ls": [0, 0, 0]}],
      "materials": {"m": {"kd": [0.6, 0.4, 0.3], "ks": [0.5, 0.5, 0.5], "shininess": 40}},
      "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "segments": )" +
                             std::to_string(segments) + R"(, "rings": )" + std::to_string(segments / 2) + R"(},
                  {"type": "plane", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [6, 6]}]})";
    auto s = load_scene_text(json, "render_context_test.json", test::source_dir());
    if (!s) ADD_FAILURE() << s.error().message;
    return s ? s.value() : Scene{};
}

size_t heap_in_use() {
    const struct mallinfo2 m = mallinfo2();  // every arena's allocated bytes, and mmap'ed chunks
    return m.uordblks + m.hblkhd;
}

bool same_bits(const Image& a, const Image& b) {
    return a.width() == b.width() && a.height() == b.height() && a.channels() == b.channels() &&
           std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(RenderContext, HoldsTheFramesBuffersUntilItGoes) {
    const Scene scene = sphere_scene(96, 64, 48);
    RenderOptions o;
    o.threads = 1;
    RenderContext context;
    EXPECT_EQ(held_bytes(context), 0u) << "a context is empty until its first frame";
    (void)render(scene, o, context);
    const size_t held = held_bytes(context);
    // The vertex stage keeps at least every vertex's world position (3 floats) in the context.
    size_t vertices = 0;
    for (const WorldMesh& m : tessellate(scene)) vertices += m.positions.size();
    EXPECT_GE(held, vertices * 3 * sizeof(float));
    // A second frame of the same scene reuses the buffers rather than growing them.
    (void)render(scene, o, context);
    EXPECT_EQ(held_bytes(context), held);
    // Moved, the buffers go with the context: the one left behind holds nothing.
    RenderContext other = std::move(context);
    EXPECT_EQ(held_bytes(other), held);
    EXPECT_EQ(held_bytes(context), 0u);
}

// A render without a context keeps nothing once its result is gone; a context keeps its frame's
// buffers until it is destroyed, and then nothing is left either. Measured on a fresh thread, so
// that nothing an earlier test rendered on this one is counted, after a warm-up render on
// another thread (the thread pool and any first-use tables are made there, once per process).
TEST(RenderContext, MemoryIsReleasedWhenTheContextGoes) {
#if defined(__SANITIZE_ADDRESS__)
    // ASan replaces glibc's allocator, and mallinfo2() then reports 0 for everything: the figure
    // this test reads does not exist there (ASan's own leak checker covers the release instead).
    GTEST_SKIP() << "mallinfo2() does not see ASan's allocator";
#endif
    const Scene scene = sphere_scene(96, 64, 48);
    RenderOptions o;
    o.threads = 1;
    std::thread([&] { (void)render(scene, o); }).join();
    size_t before = 0, after_plain = 0, with_context = 0, after_context = 0, held = 0;
    std::thread([&] {
        std::free(std::malloc(64));  // the thread's own allocator cache, made on its first malloc
        before = heap_in_use();
        (void)render(scene, o);
        after_plain = heap_in_use();
        {
            RenderContext context;
            (void)render(scene, o, context);
            held = held_bytes(context);
            with_context = heap_in_use();
        }
        after_context = heap_in_use();
    }).join();
    ASSERT_GT(held, 0u);
    // The heap holds the context's buffers while it lives: its capacities, less the rounding a
    // vector's reserve and the heap's chunk headers add (never half of it).
    EXPECT_GE(with_context - before, held / 2);
    // A frame's buffers are all of what it would keep: a quarter of them left behind is a leak
    // of buffers, not the heap's own bookkeeping (a few hundred bytes).
    EXPECT_LT(after_plain > before ? after_plain - before : 0, held / 4) << "render() without a context kept its buffers";
    EXPECT_LT(after_context > before ? after_context - before : 0, held / 4) << "a destroyed context's buffers were kept";
}

TEST(RenderContext, AnyContextRendersTheSameBits) {
    const Scene scene = sphere_scene(96, 64, 48);
    RenderOptions o;
    o.threads = 2;
    o.passes = true;
    o.per_light = true;
    const RenderResult fresh = render(scene, o);
    // A context that last drew a larger frame of another scene, with other options: its stale
    // buffers are bigger than this frame needs and hold other values.
    RenderContext used;
    {
        RenderOptions big = o;
        big.aa = 2;
        big.shading = ShadingMode::gouraud;
        (void)render(sphere_scene(200, 150, 96), big, used);
    }
    const RenderResult reused = render(scene, o, used);
    RenderContext other;
    const RenderResult own = render(scene, o, other);
    for (const RenderResult* r : {&reused, &own}) {
        EXPECT_TRUE(same_bits(fresh.color, r->color));
        EXPECT_TRUE(same_bits(fresh.passes.ambient, r->passes.ambient));
        EXPECT_TRUE(same_bits(fresh.passes.diffuse, r->passes.diffuse));
        EXPECT_TRUE(same_bits(fresh.passes.specular, r->passes.specular));
        EXPECT_TRUE(same_bits(fresh.passes.depth, r->passes.depth));
        EXPECT_TRUE(same_bits(fresh.passes.coverage, r->passes.coverage));
        ASSERT_EQ(r->passes.specular_light.size(), 2u);
        for (size_t L = 0; L < 2; ++L) EXPECT_TRUE(same_bits(fresh.passes.specular_light[L], r->passes.specular_light[L]));
    }
}

// The vertex stage keeps the last frame's triangle materials when the meshes' triangle counts and
// materials repeat (raster/vertex_stage.cpp): a frame of the same meshes with the materials
// swapped must draw the new ones, as a fresh context does.
TEST(RenderContext, SameMeshesWithOtherMaterialsDrawTheNewOnes) {
    auto scene_with = [](const char* sphere, const char* ground) {
        const std::string json = std::string(R"({"image": {"width": 64, "height": 48},
          "camera": {"type": "perspective", "eye": [0, 1, 5], "target": [0, 0, 0], "fov_y": 40, "near": 0.5, "far": 50},
          "lights": [{"type": "point", "position": [3, 4, 5], "Ld": [1, 1, 1], "Ls": [1, 1, 1]}],
          "materials": {"red": {"kd": [0.8, 0.1, 0.1], "ks": [0.5, 0.5, 0.5], "shininess": 40},
                        "blue": {"kd": [0.1, 0.1, 0.8], "ks": [0, 0, 0], "shininess": 8}},
          "objects": [{"type": "sphere", "material": ")") + sphere + R"(", "center": [0, 0, 0], "radius": 1,
                       "segments": 32, "rings": 16},
                      {"type": "plane", "material": ")" + ground + R"(", "center": [0, -1, 0], "normal": [0, 1, 0],
                       "size": [6, 6]}]})";
        auto s = load_scene_text(json, "render_context_test.json", test::source_dir());
        if (!s) ADD_FAILURE() << s.error().message;
        return s ? s.value() : Scene{};
    };
    const Scene first = scene_with("red", "blue"), swapped = scene_with("blue", "red");
    RenderOptions o;
    o.threads = 2;
    RenderContext context;
    const RenderResult before = render(first, o, context);
    const RenderResult reused = render(swapped, o, context);
    const RenderResult fresh = render(swapped, o);
    EXPECT_TRUE(same_bits(fresh.color, reused.color)) << "the context's frame kept the last frame's materials";
    // The swap must show, or the comparison above could not tell a stale frame from a right one.
    EXPECT_FALSE(same_bits(before.color, fresh.color));
}

// Set-up reads each mesh's indices in place with the mesh's first stream vertex added
// (TriangleIndices, raster/setup.h), where the vertex stage used to copy the indices of every
// frame with more than one mesh. A scene of two meshes must draw as the one mesh made of both
// (the same vertices and triangles in the same order, the second's indices shifted), and its
// context must hold no more than that one mesh's, which views its indices (before, the two-mesh
// context held 26,520 bytes more: the copy, 12 bytes for each of the 2210 triangles).
TEST(RenderContext, TwoMeshesDrawAsTheirMergedMeshAndHoldNoCopyOfTheirIndices) {
    const Scene base = sphere_scene(96, 64, 48);
    ASSERT_EQ(base.objects.size(), 2u);
    ASSERT_TRUE(base.objects[0].transform == base.objects[1].transform);  // one transform serves the merged mesh
    ASSERT_EQ(base.objects[0].material, base.objects[1].material);
    Scene split = base, merged = base;
    TriangleMesh both;
    size_t triangles = 0;
    for (size_t k = 0; k < 2; ++k) {
        const TriangleMesh m = tessellate(base.objects[k].shape);
        split.objects[k].shape = m;
        const uint32_t offset = uint32_t(both.positions.size());
        both.positions.insert(both.positions.end(), m.positions.begin(), m.positions.end());
        both.normals.insert(both.normals.end(), m.normals.begin(), m.normals.end());
        for (const auto& t : m.triangles) both.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
        triangles += m.triangles.size();
    }
    merged.objects.resize(1);
    merged.objects[0].shape = both;
    // One thread: a context holds tile scratch for each worker that took part in its frame, which
    // on two threads depends on the scheduler (a helper that wakes late takes no tile).
    RenderOptions o;
    o.threads = 1;
    RenderContext split_context, merged_context;
    const RenderResult a = render(split, o, split_context), b = render(merged, o, merged_context);
    EXPECT_TRUE(same_bits(a.color, b.color)) << "the second mesh's triangles did not reach its own vertices";
    RenderOptions two = o;
    two.threads = 2;  // set-up's chunks on two threads: the same image
    EXPECT_TRUE(same_bits(render(split, two).color, b.color));
    // The second mesh (the ground) must show, or a pair of frames that both lost it could pass:
    // it fills the lowest quarter of the view (1523 of those 1536 pixels lit as measured), so
    // half of that quarter is a margin that only a lost ground falls below.
    size_t lit = 0;
    for (int y = a.color.height() * 3 / 4; y < a.color.height(); ++y)
        for (int x = 0; x < a.color.width(); ++x) lit += a.color.at(x, y, 0) > 0.0f;
    EXPECT_GT(lit, size_t(a.color.width() * a.color.height() / 8));
    EXPECT_EQ(held_bytes(split_context), held_bytes(merged_context))
        << "the two-mesh frame holds " << triangles << " triangles' indices again";
}

}  // namespace
}  // namespace phongref
