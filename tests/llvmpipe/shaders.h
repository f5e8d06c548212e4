// The "student's" GLSL for glsl_render: the Phong reflection model of docs/shading.md written the
// way an OpenGL course writes it (uniform arrays of lights, normalize(vNormal) per fragment,
// reflect(-L, N), normalize(L + V)), in GLSL 3.30 core. Written from docs/shading.md alone, not
// from phongref's kernels, so that an agreement between the two is evidence and not a copy.
//
// glsl_render prepends a version line and a few #defines: MAX_LIGHTS (the scene's light count,
// at least 1) and one MISTAKE_* per --mistake, each switching on the wrong line a student writes
// instead of the right one (docs/mistakes.md names the same mistakes).
#pragma once

namespace glsl_render {

// Uniforms and the lighting functions, shared by every shading mode's stages.
inline constexpr const char* kLighting = R"glsl(
const int POINT_LIGHT = 0;
const int DIRECTIONAL_LIGHT = 1;
const int SPOT_LIGHT = 2;

struct Light {
    int type;
    vec3 position;      // point and spot lights, world space
    vec3 direction;     // directional and spot lights: the unit direction the light travels
    vec3 La, Ld, Ls;    // the ambient, diffuse and specular rows of the light
    vec3 attenuation;   // a, b, c of 1 / (a + b d + c d^2)
    float cosCutoff;    // spot: cos(cutoff)
    float exponent;     // spot exponent
};

struct Material {
    vec3 ka, kd, ks, ke;
    float shininess;
    bool blinn;         // true: Blinn-Phong n.h, false: Phong r.v
};

uniform Light uLights[MAX_LIGHTS];
uniform int uLightCount;
uniform vec3 uGlobalAmbient;
uniform Material uMaterial;
uniform vec3 uEye;          // world-space camera position
uniform bool uOrtho;        // orthographic camera: v is constant
uniform vec3 uViewDir;      // orthographic camera: the unit vector towards the viewer (-forward)
uniform bool uTwoSided;

// GLSL leaves pow(0, 0) undefined; the model takes 0^0 = 1 as std::pow does.
float powSafe(float x, float e) {
    return e == 0.0 ? 1.0 : pow(x, e);
}

vec3 viewVector(vec3 p) {
    return uOrtho ? uViewDir : normalize(uEye - p);
}

// Normal facing the viewer where the scene is two-sided.
vec3 faceViewer(vec3 n, vec3 v) {
    return (uTwoSided && dot(n, v) < 0.0) ? -n : n;
}

// ke + ka (La_global + sum_i La_i): not attenuated, the same at every point.
vec3 ambientTerm() {
    vec3 La = uGlobalAmbient;
    for (int i = 0; i < uLightCount; ++i) La += uLights[i].La;
    return uMaterial.ke + uMaterial.ka * La;
}

// Diffuse plus specular of every light at p, for the shading normal n (facing rule applied) and
// the unit view vector v.
vec3 lighting(vec3 p, vec3 n, vec3 v) {
    vec3 result = vec3(0.0);
    for (int i = 0; i < uLightCount; ++i) {
        vec3 L;
        float factor = 1.0;
        if (uLights[i].type == DIRECTIONAL_LIGHT) {
            L = -uLights[i].direction;
        } else {
            vec3 toLight = uLights[i].position - p;
            float d = length(toLight);
            if (d == 0.0) continue;             // at the light: no direction, no light
            L = toLight / d;
#ifndef MISTAKE_NO_ATTENUATION
            vec3 k = uLights[i].attenuation;
            factor = 1.0 / (k.x + k.y * d + k.z * d * d);
#endif
            if (uLights[i].type == SPOT_LIGHT) {
                float spotCos = dot(-L, uLights[i].direction);
                if (spotCos < uLights[i].cosCutoff) continue;   // outside the cone
                factor *= powSafe(clamp(spotCos, 0.0, 1.0), uLights[i].exponent);
            }
        }
        float NdotL = dot(n, L);
#ifndef MISTAKE_HIGHLIGHT_BEHIND
        if (NdotL <= 0.0) continue;             // light behind the surface: no diffuse, no highlight
#endif
        vec3 diffuse = uMaterial.kd * uLights[i].Ld * max(NdotL, 0.0);

        bool blinn = uMaterial.blinn;
#ifdef MISTAKE_SWAPPED_MODEL
        blinn = !blinn;
#endif
        float spec;
        if (blinn) {
#ifdef MISTAKE_UNNORMALISED_HALF_VECTOR
            vec3 H = L + v;
            spec = pow(max(dot(n, H), 0.0), uMaterial.shininess);
#else
            vec3 H = L + v;
            float lenH = length(H);
            spec = lenH > 0.0 ? powSafe(clamp(dot(n, H / lenH), 0.0, 1.0), uMaterial.shininess) : 0.0;
#endif
        } else {
            vec3 R = reflect(-L, n);
            spec = powSafe(clamp(dot(R, v), 0.0, 1.0), uMaterial.shininess);
        }
        vec3 specular = uMaterial.ks * uLights[i].Ls * spec;
        result += factor * (diffuse + specular);
    }
    return result;
}
)glsl";

// Phong shading: world position and normal interpolated, the model evaluated per fragment.
inline constexpr const char* kPhongVertex = R"glsl(
layout(location = 0) in vec3 aPosition;   // world space (phongref's tessellation)
layout(location = 1) in vec3 aNormal;     // world space, unit
uniform mat4 uView;
uniform mat4 uProjection;
out vec3 vWorldPos;
out vec3 vNormal;
void main() {
    vWorldPos = aPosition;
    vNormal = aNormal;
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
}
)glsl";

inline constexpr const char* kPhongFragment = R"glsl(
in vec3 vWorldPos;
in vec3 vNormal;
out vec4 fragColor;
void main() {
#ifdef MISTAKE_NO_NORMALIZE
    vec3 N = vNormal;                    // the interpolated normal, not renormalised
#else
    // normalize(vNormal); opposite vertex normals can interpolate to 0, which stays 0.
    float len = length(vNormal);
    vec3 N = len > 0.0 ? vNormal / len : vec3(0.0);
#endif
    vec3 V = viewVector(vWorldPos);
    N = faceViewer(N, V);
    fragColor = vec4(ambientTerm() + lighting(vWorldPos, N, V), 1.0);
}
)glsl";

// Gouraud shading: lit per vertex, the lit colour interpolated (perspective-correctly, GLSL's
// default `smooth`).
inline constexpr const char* kGouraudVertex = R"glsl(
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
uniform mat4 uView;
uniform mat4 uProjection;
out vec3 vLit;
void main() {
    vec3 V = viewVector(aPosition);
    vec3 N = faceViewer(aNormal, V);
    vLit = lighting(aPosition, N, V);
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
}
)glsl";

inline constexpr const char* kGouraudFragment = R"glsl(
in vec3 vLit;
out vec4 fragColor;
void main() {
    fragColor = vec4(ambientTerm() + vLit, 1.0);
}
)glsl";

// Flat shading: a geometry shader lights each triangle once, at its centroid, with its geometric
// normal normalize((b - a) x (c - a)), and gives all its fragments that colour.
inline constexpr const char* kFlatVertex = R"glsl(
layout(location = 0) in vec3 aPosition;
uniform mat4 uView;
uniform mat4 uProjection;
out vec3 vWorldPos;
void main() {
    vWorldPos = aPosition;
    gl_Position = uProjection * uView * vec4(aPosition, 1.0);
}
)glsl";

inline constexpr const char* kFlatGeometry = R"glsl(
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 vWorldPos[];
flat out vec3 gColor;
void main() {
    vec3 a = vWorldPos[0], b = vWorldPos[1], c = vWorldPos[2];
    vec3 face = cross(b - a, c - a);
    float len = length(face);
    vec3 N = len > 0.0 ? face / len : vec3(0.0);
    vec3 center = (a + b + c) / 3.0;
    vec3 V = viewVector(center);
    N = faceViewer(N, V);
    vec3 color = ambientTerm() + lighting(center, N, V);
    for (int k = 0; k < 3; ++k) {
        gl_Position = gl_in[k].gl_Position;
        gColor = color;
        EmitVertex();
    }
    EndPrimitive();
}
)glsl";

inline constexpr const char* kFlatFragment = R"glsl(
flat in vec3 gColor;
out vec4 fragColor;
void main() {
    fragColor = vec4(gColor, 1.0);
}
)glsl";

}  // namespace glsl_render
