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

}  // namespace phongref
