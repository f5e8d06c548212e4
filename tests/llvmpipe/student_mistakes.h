// The bugs glsl_render's GLSL can be written with (shaders.h), by the name --mistake takes: the
// catalogue's (docs/mistakes.md, with the names phongref's --mistake uses) and a held-out set that
// is deliberately in no catalogue, to measure how the grader treats bugs it does not know.
// Not for: phongref's own mistakes (src/render_api/mistakes.h); the rates tool (rates.h) asks
// phongref's parse_mistake whether it knows a name, so a catalogue name phongref does not know
// yet is measured as an open-set bug.
#pragma once
#include <string>
#include <vector>

namespace glsl_render {

struct StudentMistake {
    std::string name;     // --mistake NAME; for the catalogue, the name phongref's --mistake uses
    std::string define;   // the MISTAKE_* or HELD_OUT_* of shaders.h
    bool held_out;        // true: in no catalogue, on purpose
    double shininess_factor = 1;  // the factor the GLSL uses (shininess-scaled only)
    bool plain_window = false;    // written into a framebuffer that does not sRGB-encode
};

inline const std::vector<StudentMistake>& student_mistakes() {
    static const std::vector<StudentMistake> list = {
        // The catalogue.
        {"unnormalised-normal", "MISTAKE_NO_NORMALIZE", false},
        {"swapped-model", "MISTAKE_SWAPPED_MODEL", false},
        {"unnormalised-half-vector", "MISTAKE_UNNORMALISED_HALF_VECTOR", false},
        {"unclamped-n-dot-l", "MISTAKE_UNCLAMPED_N_DOT_L", false},
        {"highlight-behind", "MISTAKE_HIGHLIGHT_BEHIND", false},
        {"reversed-light", "MISTAKE_REVERSED_LIGHT", false},
        {"fixed-view-vector", "MISTAKE_FIXED_VIEW_VECTOR", false},
        {"light-in-view-space", "MISTAKE_LIGHT_IN_VIEW_SPACE", false},
        {"no-attenuation", "MISTAKE_NO_ATTENUATION", false},
        {"attenuated-ambient", "MISTAKE_ATTENUATED_AMBIENT", false},
        {"flat-normals", "MISTAKE_FLAT_NORMALS", false},
        {"gamma-missing", "MISTAKE_GAMMA_MISSING", false, 1, true},
        {"gamma-twice", "MISTAKE_GAMMA_TWICE", false},
        {"shininess-scaled", "MISTAKE_SHININESS_SCALED", false, 4},
        {"ld-ls-swapped", "MISTAKE_LD_LS_SWAPPED", false},
        {"reflect-wrong-sign", "MISTAKE_REFLECT_WRONG_SIGN", false},
        {"half-vector-minus-view", "MISTAKE_HALF_VECTOR_MINUS_VIEW", false},
        {"per-vertex-lighting", "MISTAKE_PER_VERTEX_LIGHTING", false},
        {"eye-space-world-lights", "MISTAKE_EYE_SPACE_WORLD_LIGHTS", false},
        {"normals-model-matrix", "MISTAKE_NORMALS_MODEL_MATRIX", false},
        {"ks-ignored", "MISTAKE_KS_IGNORED", false},
        {"spot-exponent-ignored", "MISTAKE_SPOT_EXPONENT_IGNORED", false},
        {"cutoff-as-angle", "MISTAKE_CUTOFF_AS_ANGLE", false},
        {"specular-unclamped", "MISTAKE_SPECULAR_UNCLAMPED", false},
        {"view-from-origin", "MISTAKE_VIEW_FROM_ORIGIN", false},
        {"emission-missing", "MISTAKE_EMISSION_MISSING", false},
        {"ambient-per-light", "MISTAKE_AMBIENT_PER_LIGHT", false},
        {"power-law-2.2", "MISTAKE_POWER_LAW_2_2", false, 1, true},
        // Held out: in no catalogue.
        {"light-unnormalised", "HELD_OUT_LIGHT_UNNORMALISED", true},
        {"back-face-front-normal", "HELD_OUT_BACK_FACE_FRONT_NORMAL", true},
        {"kd-on-specular", "HELD_OUT_KD_ON_SPECULAR", true},
        {"ambient-doubled", "HELD_OUT_AMBIENT_DOUBLED", true},
        {"directional-specular-negated", "HELD_OUT_DIRECTIONAL_SPECULAR_NEGATED", true},
        {"diffuse-capped", "HELD_OUT_DIFFUSE_CAPPED", true},
        {"attenuation-d-squared", "HELD_OUT_ATTENUATION_D_SQUARED", true},
        {"shininess-integer", "HELD_OUT_SHININESS_INTEGER", true},
        {"half-vector-unnormalised-l", "HELD_OUT_HALF_VECTOR_UNNORMALISED_L", true},
    };
    return list;
}

// The entry of `name`, or an alias of one (no-normalize, phong-for-blinn); nullptr if none.
inline const StudentMistake* find_student_mistake(const std::string& name) {
    const std::string n = name == "no-normalize" ? "unnormalised-normal" : name == "phong-for-blinn" ? "swapped-model" : name;
    for (const StudentMistake& m : student_mistakes())
        if (m.name == n) return &m;
    return nullptr;
}

}  // namespace glsl_render
