// The lighting model over structure-of-arrays batches of surface points (a tile's fragments,
// a mesh's vertices for Gouraud, its faces for flat shading). One specialised loop per
// (light kind, specular model, attenuation, diffuse) combination, chosen once per material and
// light, so a scene without specular, attenuation or spots never evaluates them per point.
// The formulas are shading/phong.h's: its constants (kd Ld, ks Ls, cos(cutoff)) are formed once
// per material and light, its per-point formulas are inlined into the loops; only the powers
// differ (shading/fast_pow.h here, std::pow in double). tests/conformance_test.cpp holds the two
// to each other term by term.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "scene/scene.h"
#include "shading/fast_pow.h"
#include "shading/simd.h"

namespace phongref {

// Points to shade: position, unit normal (already facing the viewer if two-sided), unit view vector.
struct PointBatch {
    const float *px, *py, *pz, *nx, *ny, *nz, *vx, *vy, *vz;
};
// Where a light's terms go; each pointer to n floats, added to (+=). lambert may be null.
struct TermOutput {
    float *dr, *dg, *db, *sr, *sg, *sb;
    float* lambert;
};

enum class KernelLightKind : uint8_t { point, directional, spot };
enum class KernelSpecular : uint8_t { none, phong, blinn_phong };

// A light as the kernels see it, with the material's colours folded in (phong.h's kd_Ld, ks_Ls).
struct KernelLight {
    KernelLightKind kind = KernelLightKind::point;
    KernelSpecular specular = KernelSpecular::none;
    bool attenuated = false;
    bool diffuse = false;
    float position[3] = {0, 0, 0};
    float l[3] = {0, 1, 0};          // directional: unit direction to the light
    float spot_axis[3] = {0, -1, 0};  // s
    float cos_cutoff = 0, spot_exponent = 0;
    float att_a = 1, att_b = 0, att_c = 0;
    float kd_Ld[3] = {0, 0, 0}, ks_Ls[3] = {0, 0, 0};
    float shininess = 1;
    int shininess_int = -1, spot_power_int = -1;  // >= 0: the exponent is this whole number
    bool contributes() const { return diffuse || specular != KernelSpecular::none; }
};

// Folds a light and a material into a KernelLight, deciding which terms exist at all.
KernelLight make_kernel_light(const Light& light, const Material& material);

// Adds light's diffuse and specular terms for points [0, n) of the batch into out.
void shade_batch(const KernelLight& light, const PointBatch& points, int n, const TermOutput& out);

}  // namespace phongref
