// The rasteriser's vertex stage: world-space meshes -> the vertex stream set-up reads (clip-volume
// outcodes, snapped screen positions, attributes and their plane values).
// Not for: clipping or triangle set-up (raster/setup.cpp), anything per fragment.
#pragma once
#include <vector>

#include "raster/frame_context.h"
#include "raster/setup.h"
#include "scene/tessellate.h"

namespace phongref {

// Fills s, reusing its buffers' capacity from an earlier frame.
void build_vertex_stream(const FrameContext& fc, const std::vector<WorldMesh>& meshes, const AttributeLayout& layout,
                         const Viewport& vp, int threads, VertexStream& s);

// The vertex stage's transform of n positions, 16 at a time: world copies (3 floats each) and
// screen_vertex (raster/setup.h) of their float clip positions m p (m: world to clip, row-major).
// What build_vertex_stream runs on every mesh; here for the test against the scalar form.
void transform_vertices(const float* m, const Vec3* positions, size_t n, const Viewport& vp, float* world,
                        ScreenVertex* screen);

}  // namespace phongref
