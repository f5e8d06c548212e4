// Whether the cross-validation can check a scene at all, judged from phongref's own render with
// the comparison's own masks and constants: the rule the scene generator (scenegen) draws until
// it holds, so that no generated scene ends in "nothing to compare" or leaves an object or a
// light unchecked. Not for: the checks themselves (core.cpp) or drawing scenes.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.h"
#include "shading/phong.h"

namespace phongref {

// SceneTerms and scene_terms, what the scene holds term by term, are the model's (shading/phong.h).

// Below this share of a light's brightest diffuse value (inside the compared region) the
// falloff takes no ratio, even from float images: a relative deviation there is invisible (1e-4
// of a 0.5 peak is 1/80 of an 8-bit step), and a spot's cos^e or an attenuation can drive the
// values into float's denormal range, where the ratio of two correct renderers is anything.
inline constexpr double kFalloffFloorShare = 1e-4;
// A light's falloff needs this many samples to say anything: with fewer the law is a handful
// of pixels, which a single mis-sampled one could decide.
inline constexpr int kMinFalloffSamples = 8;
// The checkability rule asks each object for this many compared pixels (base mask, masks.h),
// and each light for this many compared pixels it lights: the falloff's own sample count, so
// that any one object could determine a light's law by itself, and no object is "checked" by a
// handful of pixels that one mis-sampled pixel could decide.
inline constexpr int kMinCheckablePixels = kMinFalloffSamples;

struct Checkability {
    // Per object: the compared pixels (base_mask with phongref's own coverage and ids as the
    // other renderer's) that show it.
    std::vector<int64_t> object_pixels;
    // Per light: the compared pixels inside its cone continuity mask at n.l > kFalloffCosFloor
    // where, for a light with a diffuse term, phongref's diffuse value is at least
    // kFalloffFloorShare of the light's brightest in that region (the falloff check's samples
    // before the external image's precision floor); for a light with only a specular term, the
    // terminator mask too (the highlight's region). A light with neither term lights nothing
    // and is not counted (-1).
    std::vector<int64_t> light_pixels;
    // Empty: checkable. Else the first unmet condition, one line.
    std::string reason;
    bool checkable() const { return reason.empty(); }
};

// Renders `scene` with phongref at its own image size (one thread: the answer must not depend
// on the machine's thread count) and measures the rule above.
Checkability checkability(const Scene& scene);

}  // namespace phongref
