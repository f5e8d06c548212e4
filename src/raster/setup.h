// Stage 1 of the rasteriser (after llvmpipe's split): vertex processing, homogeneous clipping,
// fixed-point snapping and triangle set-up, and binning into screen tiles. Produces plain
// records for the coverage stage (raster/render.cpp); knows nothing of pixels' colours.
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "base/huge_pages.h"
#include "scene/scene.h"
#include "scene/tessellate.h"

namespace phongref {

// Sub-pixel precision: vertices snap to 1/256 of a sample (8 fractional bits). The guard band
// (kGuardBandSamples) keeps every snapped coordinate within +-2^28, so an edge function
// (dx * dy with |dx|, |dy| < 2^29) stays below 2^59 and evaluates exactly in int64.
inline constexpr int kSubpixelBits = 8;
inline constexpr int64_t kSubpixelOne = int64_t(1) << kSubpixelBits;
inline constexpr double kGuardBandSamples = double(1 << 19);
// Square screen tiles, in samples: one worker owns a tile's depth, materials and pixels, so threads
// never share a cache line of output. 64 x 64 keeps a tile's buffers (4096 samples x 24 bytes:
// depth, material and four planes for Phong shading) in L2.
inline constexpr int kTileSize = 64;

struct alignas(32) SetupTriangle {
    int32_t x[3], y[3];   // snapped sample-space coordinates, ordered so area2 > 0
    int32_t bias[3];      // top-left rule: 0 on top and left edges, -1 on the others
    int32_t material;
    int32_t min_x, min_y, max_x, max_y;  // covered sample range, inclusive, inside the image
};
// Edge k runs from vertex k to vertex k+1; its function at sample (X, Y) in fixed point is
// E_k = (x_{k+1} - x_k)(Y - y_k) - (y_{k+1} - y_k)(X - x_k), zero on the edge and area2 at the
// opposite vertex. Coverage uses E_k only; what a covered sample interpolates comes from the
// triangle's planes.

// Every quantity a fragment needs is affine in screen space once divided by w (the divide is
// undone per fragment): plane 0 is z_ndc, plane 1 is 1/w, plane 2 + j is attribute j / w.
// A plane is (value at the centre of sample (min_x, min_y), d/dX, d/dY), per sample. Planes
// are stored in groups of eight, as eight values, eight d/dX, eight d/dY, so that set-up
// computes a group with one vector operation per step.
inline constexpr int kPlaneDepth = 0, kPlaneInvW = 1, kPlaneFirstAttribute = 2;
inline constexpr int kPlaneGroup = 8;
inline int plane_count(int stride) { return kPlaneFirstAttribute + stride; }
inline int plane_groups(int stride) { return (plane_count(stride) + kPlaneGroup - 1) / kPlaneGroup; }
inline int plane_floats(int stride) { return 3 * kPlaneGroup * plane_groups(stride); }
// Plane k of a triangle's planes: [0] its value, [kPlaneGroup] d/dX, [2 kPlaneGroup] d/dY.
inline const float* plane_at(const float* planes, int k) {
    return planes + 3 * kPlaneGroup * (k / kPlaneGroup) + k % kPlaneGroup;
}

// A vertex after the vertex stage, ready for set-up without a divide: its clip-volume outcode
// (0: inside every plane, so the screen fields are valid) and its snapped screen position.
struct ScreenVertex {
    int32_t x = 0, y = 0;  // sample space, 1/256 of a sample
    float z = 0, inv_w = 0;
    uint32_t outcode = 0;
};

// What set-up reads of a vertex: ScreenVertex without z and 1/w, which reach set-up as the
// vertex's plane values. 12 bytes where ScreenVertex has 20: on the 1M-triangle frame 4 MB fewer
// writes in the vertex stage and a smaller spread of set-up's gathers (bench/README.md, issue 25).
struct StreamVertex {
    int32_t x = 0, y = 0;  // sample space, 1/256 of a sample
    uint32_t outcode = 0;
    StreamVertex() = default;
    StreamVertex(const ScreenVertex& v) : x(v.x), y(v.y), outcode(v.outcode) {}  // NOLINT: a narrowing view
};

// An array of the vertex stream that set-up reads through operator[]: items [0, viewed) from a
// mesh's own array that holds the same values (build_vertex_stream), the others from the
// stream's own buffer, at the same index. A view of a mesh lasts for the frame it was built in.
// Copies are refused: a copy's view could point at the original's buffer.
template <class T, class Storage>
struct StreamArray {
    using value_type = T;
    Storage own;
    const T* view = nullptr;
    size_t viewed = 0;
    StreamArray() = default;
    StreamArray(StreamArray&&) noexcept = default;
    StreamArray& operator=(StreamArray&&) noexcept = default;
    StreamArray(const StreamArray&) = delete;
    StreamArray& operator=(const StreamArray&) = delete;
    const T& operator[](size_t i) const { return i < viewed ? view[i] : own.data()[i]; }
    size_t capacity() const { return own.capacity(); }
    void push_back(const T& v) { own.push_back(v); }  // a stream built item by item (tests)
};

// Triangles [first, next run's first) of the stream take their stream vertex indices from
// `indices`: triangle first + i has vertices indices[3 i + k] + vertex_offset.
struct IndexRun {
    size_t first = 0;
    const uint32_t* indices = nullptr;
    uint32_t vertex_offset = 0;
};

// The stream's triangles' vertex indices, as runs in triangle order: a mesh drawn with shared
// vertices is read in place with its first stream vertex as the offset (copying its indices was
// 12 of the vertex stage's writes on the 1M-triangle frame, bench/README.md), a mesh drawn with
// three vertices per face from `own`. A view lasts for the frame it was built in. No runs: `own`
// holds every triangle's indices (a stream built item by item, as the tests build it).
struct TriangleIndices {
    using value_type = uint32_t;
    std::vector<uint32_t> own;
    std::vector<IndexRun> runs;
    size_t capacity() const { return own.capacity(); }
    void push_back(uint32_t v) { own.push_back(v); }
};

// Every vertex of the scene after the vertex stage: world position, screen position, `stride`
// attribute floats, and the values its triangles' planes pass through there. The clipper
// recomputes a clipped triangle's clip positions in double from the world positions.
// world and attr view the first mesh's positions and normals where it is drawn with shared
// vertices, triangles every such mesh's indices (the same values; the copies were up to 24 of the
// vertex stage's 54 MB of writes on the 1M-triangle frame, bench/README.md).
struct VertexStream {
    int stride = 0;
    double view_projection[16] = {};   // world to clip, row-major
    StreamArray<float, BigVector<float>> world;  // x y z per vertex
    BigVector<StreamVertex> screen;    // per vertex
    StreamArray<float, BigVector<float>> attr;   // stride floats per vertex
    BigVector<float> plane_values;     // kPlaneGroup plane_groups(stride) floats per vertex
    TriangleIndices triangles;         // 3 vertex indices per triangle
    std::vector<int32_t> triangle_material;
    // (triangle count, material) per mesh that triangle_material was last filled for: its values
    // are the materials of those runs, so a frame of the same runs leaves it as it is.
    std::vector<std::pair<size_t, int>> material_runs;
};

// One chunk of input triangles after set-up, with their planes and tile bins. Aligned to a
// cache line: set-up appends to a chunk's vectors per triangle, and two threads appending to
// neighbouring chunks in one line doubled the cost of set-up.
struct alignas(64) SetupChunk {
    BigVector<SetupTriangle> triangles;
    BigVector<float> planes;           // plane_floats(stride) per triangle
    std::vector<uint32_t> bin_begin;   // per tile, into bin_items; size tiles + 1
    std::vector<uint32_t> bin_items;   // indices into triangles, in input order within a tile
};

struct Viewport {
    int width = 0, height = 0;  // in samples
    // Tile side in samples: kTileSize rounded down to a multiple of the samples per pixel, so
    // that a tile holds whole pixels and resolves them itself.
    int tile = kTileSize;
    int tiles_x = 0, tiles_y = 0;
};

// The outcode of a clip position against the near, far and guard-band planes, and its snapped
// screen position (valid where the outcode is 0).
ScreenVertex screen_vertex(const float* clip, const Viewport& vp);
// The plane values at a vertex inside the clip volume: z_ndc, 1/w, attr_j / w, zero padding.
void plane_values(const ScreenVertex& v, const float* attr, int stride, float* out);

// Set-up of triangles [first, last) of the stream into chunk.
void setup_chunk(const VertexStream& stream, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                 SetupChunk& chunk);

}  // namespace phongref
