// Small deliberate changes to a loaded scene, to prove that the cross-validation catches a wrong
// external render (the external renderer draws the mutated scene, phongref the original).
// Not for: generating scenes (random_scene.h) or any change a user would want.
#pragma once
#include <cstdint>
#include <optional>
#include <string>

#include "scene/scene.h"

namespace phongref {

enum class Mutation {
    light_moved,           // point/spot light moved by 2% of its distance to the objects' centre,
                           // perpendicular to the line to it; directional light turned by 0.02 rad
    shininess,             // shininess x0.8 (a material with ks != 0 and shininess > 0)
    kd,                    // kd x1.01 (a material with kd != 0)
    ks,                    // ks x1.01 (a material with ks != 0)
    attenuation_distance,  // att(d) -> att(1.05 d): b x1.05, c x1.05^2 (a point/spot light with b or c != 0)
    specular_model,        // Phong <-> Blinn-Phong (a material with ks != 0)
    spot_exponent,         // exponent x1.2 (a spot light with exponent > 0)
    light_channel_swap,    // two different channels of one light's Ld or Ls swapped
};
inline constexpr Mutation kAllMutations[] = {
    Mutation::light_moved,          Mutation::shininess,      Mutation::kd,
    Mutation::ks,                   Mutation::attenuation_distance, Mutation::specular_model,
    Mutation::spot_exponent,        Mutation::light_channel_swap,
};

const char* to_string(Mutation m);  // "light_moved", "shininess", ... (the enumerator's name)
std::optional<Mutation> mutation_from_string(const std::string& name);

struct MutatedScene {
    Scene scene;
    // One line saying what changed, e.g.
    // light 1 "key" moved by 0.12 (2% of its distance 6 to the scene centre)
    std::string what;
};

// The scene with mutation m applied to one target (a light or a material), chosen from `seed`
// among the targets it applies to; only materials used by some object count, since changing an
// unused one changes no pixel. nullopt when no target applies (no spot light with exponent > 0,
// no attenuated light, no used material with ks != 0, ...). Deterministic for one build.
std::optional<MutatedScene> mutate(const Scene& scene, Mutation m, uint64_t seed);

}  // namespace phongref
