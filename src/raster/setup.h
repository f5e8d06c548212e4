// Stage 1 of the rasteriser (after llvmpipe's split): vertex processing, homogeneous clipping,
// fixed-point snapping and triangle set-up, and binning into screen tiles. Produces plain
// records for the coverage stage (raster/render.cpp); knows nothing of pixels' colours.
#pragma once
#include <cstdint>
#include <vector>

#include "image/huge_pages.h"
#include "scene/scene.h"
#include "scene/tessellate.h"

namespace phongref {

// Sub-pixel precision: vertices snap to 1/256 of a sample (8 fractional bits). The guard band
// (kGuardBandSamples) keeps every snapped coordinate within +-2^28, so an edge function
// (dx * dy with |dx|, |dy| < 2^29) stays below 2^59 and evaluates exactly in int64.
inline constexpr int kSubpixelBits = 8;
inline constexpr int64_t kSubpixelOne = int64_t(1) << kSubpixelBits;
inline constexpr double kGuardBandSamples = double(1 << 19);
// Square screen tiles, in samples: one worker owns a tile's depth, ids and pixels, so threads
// never share a cache line of output. 64 x 64 keeps a tile's buffers (4096 x 8 bytes) in L1/L2.
inline constexpr int kTileSize = 64;
inline constexpr uint32_t kNoTriangle = 0xffffffffu;

// A vertex reference: below kExtraVertexBit an index into the shared vertex stream, otherwise
// (with the bit cleared) into the vertices that clipping made in the triangle's own chunk.
inline constexpr uint32_t kExtraVertexBit = 0x80000000u;

struct SetupTriangle {
    int32_t x[3], y[3];   // snapped sample-space coordinates, ordered so area2 > 0
    int32_t bias[3];      // top-left rule: 0 on top and left edges, -1 on the others
    int64_t area2;        // twice the signed area in fixed point, > 0
    float inv_area2;      // 1 / area2, for the fragment weights
    float z0, dz1, dz2;   // z_ndc = z0 + dz1 E2 + dz2 E0 (E_k the edge functions below)
    float inv_w[3];       // 1 / w_clip per vertex, for perspective-correct weights
    uint32_t v[3];        // vertex references
    int32_t material;
    int32_t min_x, min_y, max_x, max_y;  // covered sample range, inclusive, inside the image
};
// Edge k runs from vertex k to vertex k+1; its function at sample (X, Y) in fixed point is
// E_k = (x_{k+1} - x_k)(Y - y_k) - (y_{k+1} - y_k)(X - x_k), zero on the edge and area2 at the
// opposite vertex, so the screen-space weights are lambda_{k+2} = E_k / area2.

// Every vertex of the scene after the vertex stage: clip position and `stride` attribute floats.
struct VertexStream {
    int stride = 0;
    BigVector<float> clip;   // x y z w per vertex
    BigVector<float> attr;   // stride floats per vertex
    std::vector<uint32_t> triangles;  // 3 vertex indices per triangle
    std::vector<int32_t> triangle_material;
};

// One chunk of input triangles after set-up, with its own clip-made vertices and tile bins.
struct SetupChunk {
    BigVector<SetupTriangle> triangles;
    std::vector<float> extra_clip, extra_attr;
    std::vector<uint32_t> bin_begin;   // per tile, into bin_items; size tiles + 1
    std::vector<uint32_t> bin_items;   // indices into triangles, in input order within a tile
};

struct Viewport {
    int width = 0, height = 0;  // in samples
    int tiles_x = 0, tiles_y = 0;
};

// Set-up of triangles [first, last) of the stream into chunk.
void setup_chunk(const VertexStream& stream, const Viewport& vp, bool cull_back_faces, size_t first, size_t last,
                 SetupChunk& chunk);

}  // namespace phongref
