// The masks of the cross-validation: which pixels two renderers can be expected to agree on.
// Each is 1-channel, 1 = compare, 0 = leave out, and derived from what phongref knows about
// the scene (its depth, normal and coverage passes) plus the external renderer's coverage and
// object ids. Not for: the checks (core.cpp) or rendering.
#pragma once
#include "image/image.h"
#include "scene/scene.h"

namespace phongref {

// World position of each covered pixel's sample, from the depth pass (eye-space distance along
// the view axis) and the primary ray through the pixel centre; NaN where the depth is +inf.
Image world_positions(const Camera& camera, const Image& depth);

// 1 where the pixel and its 8 neighbours hold the same value of `object_id` (channel 0):
// occlusion boundaries inside covered areas, where which surface a pixel centre sees is
// decided by float rounding of depth in either renderer.
Image same_object_mask(const Image& object_id);

// 1 where the inverse depth (linear in screen space on any plane) has no kink at the pixel or
// its neighbours: folds of one object in front of itself (a leg over a body), which neither
// the coverage nor the object id shows.
Image fold_mask(const Image& depth);

// 1 where the shading normal is not grazing: with two-sided shading the normal flips where the
// interpolated n.v crosses 0, a step in every term that a sample 1/512 px away (phongref's
// vertex snapping) or 0.01 px away (Cycles' filter) lands on the other side of.
Image grazing_mask(const Camera& camera, const Image& positions, const Image& normals);

// Light `light`'s discontinuities of the model, each mask 0 on both sides of the step:
//   cone        a spot light's cone edge (the spot factor jumps from cos(cutoff)^e to 0); all 1
//               for other lights;
//   terminator  where n.l changes sign: the specular term jumps from S(n.l -> 0+) to 0 there
//               (the diffuse term is continuous: it needs only `cone`).
struct LightContinuity {
    Image cone, terminator;
};
LightContinuity light_continuity(const Light& light, const Image& positions, const Image& normals);

// a * b per pixel (in place into a).
void multiply_into(Image& a, const Image& b);
int64_t count_nonzero(const Image& mask);

}  // namespace phongref
