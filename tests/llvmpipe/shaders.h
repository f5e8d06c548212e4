// The "student's" GLSL for glsl_render: the Phong reflection model of docs/shading.md written the
// way an OpenGL course writes it (uniform arrays of lights, normalize(vNormal) per fragment,
// reflect(-L, N), normalize(L + V)), in GLSL 3.30 core. Written from docs/shading.md alone, not
// from phongref's kernels, so that an agreement between the two is evidence and not a copy.
// Not for: deciding what a mistake is called (student_mistakes.h lists the names).
//
// glsl_render prepends a version line and a few #defines: MAX_LIGHTS (the scene's light count,
// at least 1) and one MISTAKE_* per --mistake. Each MISTAKE_* switches on the wrong line a
// student writes, kept next to the right one. Some are in phongref's catalogue
// (docs/mistakes.md); the HELD_OUT_* ones deliberately are not (student_mistakes.h).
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
    float cutoff;       // spot: the cutoff angle itself, in radians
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
uniform mat4 uView;
uniform mat4 uProjection;
uniform mat3 uModel;        // the object's model matrix (its linear part)
uniform vec2 uClipScale;    // +-1: glsl_render's mirrored draw (another fill rule), else 1
uniform vec2 uClipShift;    // NDC offset: the whole image moved by a (sub)pixel
uniform bool uUnormWindow;  // the output is an 8-bit window: NaN stored as 0, clamped to [0, 1]

// GLSL leaves pow(0, 0) undefined; the model takes 0^0 = 1 as std::pow does.
float powSafe(float x, float e) {
    return e == 0.0 ? 1.0 : pow(x, e);
}

vec4 toClip(vec3 worldPos) {
    vec4 c = uProjection * uView * vec4(worldPos, 1.0);
    c.xy = c.xy * uClipScale + uClipShift * c.w;
    return c;
}

// The space the lighting is done in: world space. The classic eye-space mistake moves points
// and normals by the view matrix and leaves the lights' world coordinates as they are.
vec3 lightingPosition(vec3 worldPos) {
#ifdef MISTAKE_EYE_SPACE_WORLD_LIGHTS
    return (uView * vec4(worldPos, 1.0)).xyz;       // vPos = (view * vec4(aPos, 1)).xyz
#else
    return worldPos;
#endif
}
vec3 lightingNormal(vec3 worldNormal, vec3 objectNormal) {
#if defined(MISTAKE_EYE_SPACE_WORLD_LIGHTS)
    return mat3(uView) * worldNormal;               // vNormal = mat3(view) * aNormal
#elif defined(MISTAKE_NORMALS_MODEL_MATRIX)
    return uModel * objectNormal;                   // vNormal = mat3(model) * aNormal
#else
    return worldNormal;                             // vNormal = normalMatrix * aNormal (inverse transpose)
#endif
}

vec3 viewVector(vec3 p) {
#ifdef MISTAKE_EYE_SPACE_WORLD_LIGHTS
    return uOrtho ? vec3(0.0, 0.0, 1.0) : normalize(-p);   // right for eye-space points
#else
    return uOrtho ? uViewDir : normalize(uEye - p);
#endif
}

// The view vector the lighting uses; v (the true one) still decides which side faces the viewer.
vec3 shadingView(vec3 p, vec3 v) {
#if defined(MISTAKE_FIXED_VIEW_VECTOR)
    return uViewDir;                        // V = vec3(0, 0, 1) in eye space, also in perspective
#elif defined(MISTAKE_VIEW_FROM_ORIGIN)
    return normalize(-p);                   // V = normalize(-fragPos), with fragPos in world space
#else
    return v;
#endif
}

// Normal facing the viewer where the scene is two-sided.
vec3 faceViewer(vec3 n, vec3 v) {
#ifdef HELD_OUT_BACK_FACE_FRONT_NORMAL
    return n;                               // no `if (!gl_FrontFacing) N = -N;`
#else
    return (uTwoSided && dot(n, v) < 0.0) ? -n : n;
#endif
}

// ke + ka (La_global + sum_i La_i): not attenuated, the same at every point.
vec3 ambientTerm() {
    vec3 La = uGlobalAmbient;
#if defined(MISTAKE_AMBIENT_PER_LIGHT)
    La = vec3(0.0);                         // ka * globalAmbient is added inside the light loop
#elif !defined(MISTAKE_ATTENUATED_AMBIENT)
    for (int i = 0; i < uLightCount; ++i) La += uLights[i].La;
#endif
    vec3 ambient = uMaterial.ka * La;
#ifdef HELD_OUT_AMBIENT_DOUBLED
    ambient += uMaterial.ka * La;           // ambient added once before the loop and once after
#endif
#ifdef MISTAKE_EMISSION_MISSING
    return ambient;                         // ke left out
#else
    return uMaterial.ke + ambient;
#endif
}

// The light's position and travel direction as the lighting sees them.
vec3 lightPosition(int i) {
#ifdef MISTAKE_LIGHT_IN_VIEW_SPACE
    return (uView * vec4(uLights[i].position, 1.0)).xyz;  // light to eye space, points left in world
#else
    return uLights[i].position;
#endif
}
vec3 lightDirection(int i) {
#ifdef MISTAKE_LIGHT_IN_VIEW_SPACE
    return mat3(uView) * uLights[i].direction;
#else
    return uLights[i].direction;
#endif
}

float shininess() {
    float alpha = uMaterial.shininess;
#ifdef MISTAKE_SHININESS_SCALED
    alpha *= 4.0;                           // pow(..., 4.0 * shininess): a Phong-to-Blinn rule where none was asked
#endif
#ifdef HELD_OUT_SHININESS_INTEGER
    alpha = float(int(alpha));              // uniform int uShininess: the fraction dropped
#endif
    return alpha;
}

// The specular factor S for unit n, l (Lh: the l the half vector is made from) and v.
float specularFactor(vec3 n, vec3 L, vec3 Lh, vec3 v) {
    bool blinn = uMaterial.blinn;
#ifdef MISTAKE_SWAPPED_MODEL
    blinn = !blinn;
#endif
    float alpha = shininess();
    float base;
    if (blinn) {
#if defined(MISTAKE_HALF_VECTOR_MINUS_VIEW)
        vec3 H = normalize(Lh - v);         // normalize(L - V)
#else
        vec3 H = Lh + v;
#endif
#ifdef MISTAKE_UNNORMALISED_HALF_VECTOR
        return pow(max(dot(n, H), 0.0), alpha);  // H = L + V, not normalised
#endif
        float lenH = length(H);
        if (lenH == 0.0) return 0.0;
        base = dot(n, H / lenH);
    } else {
#ifdef MISTAKE_REFLECT_WRONG_SIGN
        vec3 R = reflect(L, n);             // reflect(L, N), not reflect(-L, N)
#else
        vec3 R = reflect(-L, n);
#endif
        base = dot(R, v);
    }
#ifdef MISTAKE_SPECULAR_UNCLAMPED
    return pow(base, alpha);                // no max(., 0.0): NaN for a negative base on Mesa
#else
    return powSafe(clamp(base, 0.0, 1.0), alpha);
#endif
}

// Diffuse plus specular of every light at p, for the shading normal n (facing rule applied) and
// the unit view vector v.
vec3 lighting(vec3 p, vec3 n, vec3 v) {
    vec3 result = vec3(0.0);
    for (int i = 0; i < uLightCount; ++i) {
#ifdef MISTAKE_AMBIENT_PER_LIGHT
        result += uMaterial.ka * uGlobalAmbient;    // ambient += ka * globalAmbient, per light
#endif
        vec3 L;
        vec3 Lh;                            // the l the half vector is made from
        float factor = 1.0;
        if (uLights[i].type == DIRECTIONAL_LIGHT) {
            L = -lightDirection(i);
            Lh = L;
        } else {
            vec3 toLight = lightPosition(i) - p;
            float d = length(toLight);
            if (d == 0.0) continue;             // at the light: no direction, no light
#ifdef HELD_OUT_LIGHT_UNNORMALISED
            L = toLight;                        // L = lightPos - fragPos, no normalize
#else
            L = toLight / d;
#endif
#ifdef HELD_OUT_HALF_VECTOR_UNNORMALISED_L
            Lh = toLight;                       // H = normalize(lightPos - fragPos + V)
#else
            Lh = L;
#endif
            vec3 k = uLights[i].attenuation;
#if defined(HELD_OUT_ATTENUATION_D_SQUARED)
            factor = 1.0 / (d * d);             // the inverse-square law, a, b, c unused
#elif !defined(MISTAKE_NO_ATTENUATION)
            factor = 1.0 / (k.x + k.y * d + k.z * d * d);
#endif
            if (uLights[i].type == SPOT_LIGHT) {
                float spotCos = dot(-L, lightDirection(i));
#ifdef MISTAKE_CUTOFF_AS_ANGLE
                bool outside = spotCos < uLights[i].cutoff;     // dot(-L, S) < radians(cutoff)
#else
                bool outside = spotCos < uLights[i].cosCutoff;  // outside the cone
#endif
#ifdef SPOT_AS_FACTOR
                if (outside) factor = 0.0;          // spot = 0: the terms are still computed, times 0
#else
                if (outside) continue;
#endif
#ifndef MISTAKE_SPOT_EXPONENT_IGNORED
                factor *= powSafe(clamp(spotCos, 0.0, 1.0), uLights[i].exponent);
#endif
            }
        }
#ifdef MISTAKE_ATTENUATED_AMBIENT
        result += factor * uMaterial.ka * uLights[i].La;    // ambient *= attenuation * intensity
#endif
#ifdef MISTAKE_REVERSED_LIGHT
        L = -L;                                 // L = normalize(fragPos - lightPos); the cone test above kept the light's own
        Lh = -Lh;
#endif
        float NdotL = dot(n, L);
#if defined(MISTAKE_UNCLAMPED_N_DOT_L)
        float diff = NdotL;                     // no max(., 0.0)
#elif defined(HELD_OUT_DIFFUSE_CAPPED)
        float diff = clamp(NdotL, 0.0, 0.5);    // clamp(dot(N, L), 0.0, 0.5)
#else
        float diff = max(NdotL, 0.0);
#endif
        float spec = 0.0;
#ifndef MISTAKE_HIGHLIGHT_BEHIND
        if (NdotL > 0.0)                        // light behind the surface: no highlight
#endif
        {
            vec3 Ls = L;
#ifdef HELD_OUT_DIRECTIONAL_SPECULAR_NEGATED
            if (uLights[i].type == DIRECTIONAL_LIGHT) { Ls = -Ls; Lh = -Lh; }  // specular uses lightDir itself
#endif
            spec = specularFactor(n, Ls, Lh, v);
        }
#ifdef MISTAKE_LD_LS_SWAPPED
        vec3 diffuse = uMaterial.kd * uLights[i].Ls * diff;
        vec3 specular = uMaterial.ks * uLights[i].Ld * spec;
#else
        vec3 diffuse = uMaterial.kd * uLights[i].Ld * diff;
#if defined(MISTAKE_KS_IGNORED)
        vec3 specular = uLights[i].Ls * spec;                    // Ls * spec, ks left out
#elif defined(HELD_OUT_KD_ON_SPECULAR)
        vec3 specular = uMaterial.kd * uLights[i].Ls * spec;     // kd where ks belongs
#else
        vec3 specular = uMaterial.ks * uLights[i].Ls * spec;
#endif
#endif
        result += factor * (diffuse + specular);
    }
    return result;
}

// What the fragment writes. The right line writes the linear colour into a framebuffer that
// encodes it with the sRGB curve (glEnable(GL_FRAMEBUFFER_SRGB); glsl_render encodes when it
// writes the PNG). gamma-missing and power-law-2.2 write into a plain framebuffer instead
// (glsl_render then stores the value as the 8-bit code itself).
vec3 present(vec3 c) {
#if defined(MISTAKE_GAMMA_TWICE)
    c = pow(c, vec3(1.0 / 2.2));            // into a framebuffer that encodes again
#elif defined(MISTAKE_POWER_LAW_2_2)
    c = pow(c, vec3(1.0 / 2.2));            // by hand, into a plain framebuffer: 2.2 instead of sRGB
#endif
    // Not a student's line: the window. An 8-bit colour buffer clamps to [0, 1] (OpenGL 4.6
    // core, 2.3.5.2) and stores NaN as 0 (Direct3D's float-to-UNORM rule; OpenGL leaves NaN
    // open); glsl_render draws into RGBA32F, so it does that here, per fragment, before any
    // multisample resolve.
    if (uUnormWindow) c = clamp(mix(c, vec3(0.0), isnan(c)), 0.0, 1.0);
    return c;
}
)glsl";

// Phong shading: world position and normal interpolated, the model evaluated per fragment.
// (per-vertex-lighting: the same model evaluated in the vertex shader, Gouraud where Phong was asked.)
inline constexpr const char* kPhongVertex = R"glsl(
layout(location = 0) in vec3 aPosition;   // world space (phongref's tessellation)
layout(location = 1) in vec3 aNormal;     // world space, unit
layout(location = 2) in vec3 aObjectNormal;  // object space, unit (normals-model-matrix only)
out vec3 vWorldPos;
out vec3 vNormal;
#ifdef MISTAKE_PER_VERTEX_LIGHTING
out vec3 vLit;
#endif
void main() {
    vWorldPos = lightingPosition(aPosition);
    vNormal = lightingNormal(aNormal, aObjectNormal);
#ifdef MISTAKE_PER_VERTEX_LIGHTING
    vec3 V = viewVector(vWorldPos);                  // lighting() called here, not in the fragment shader
    vLit = lighting(vWorldPos, faceViewer(normalize(vNormal), V), shadingView(vWorldPos, V));
#endif
    gl_Position = toClip(aPosition);
}
)glsl";

inline constexpr const char* kPhongFragment = R"glsl(
in vec3 vWorldPos;
in vec3 vNormal;
#ifdef MISTAKE_PER_VERTEX_LIGHTING
in vec3 vLit;
#endif
out vec4 fragColor;
void main() {
#ifdef MISTAKE_PER_VERTEX_LIGHTING
    fragColor = vec4(present(ambientTerm() + vLit), 1.0);
#else
#if defined(MISTAKE_NO_NORMALIZE)
    vec3 N = vNormal;                    // the interpolated normal, not renormalised
#elif defined(MISTAKE_FLAT_NORMALS)
    // normalize(cross(dFdx(pos), dFdy(pos))), turned to the side the vertex normals face (its
    // sign depends on the window's y direction)
    vec3 N = normalize(cross(dFdx(vWorldPos), dFdy(vWorldPos)));
    if (dot(N, vNormal) < 0.0) N = -N;
#else
    // normalize(vNormal); opposite vertex normals can interpolate to 0, which stays 0.
    float len = length(vNormal);
    vec3 N = len > 0.0 ? vNormal / len : vec3(0.0);
#endif
    vec3 V = viewVector(vWorldPos);
    N = faceViewer(N, V);
    fragColor = vec4(present(ambientTerm() + lighting(vWorldPos, N, shadingView(vWorldPos, V))), 1.0);
#endif
}
)glsl";

// Gouraud shading: lit per vertex, the lit colour interpolated (perspective-correctly, GLSL's
// default `smooth`).
inline constexpr const char* kGouraudVertex = R"glsl(
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec3 aObjectNormal;
out vec3 vLit;
void main() {
    vec3 p = lightingPosition(aPosition);
    vec3 V = viewVector(p);
    vec3 N = faceViewer(normalize(lightingNormal(aNormal, aObjectNormal)), V);
    vLit = lighting(p, N, shadingView(p, V));
    gl_Position = toClip(aPosition);
}
)glsl";

inline constexpr const char* kGouraudFragment = R"glsl(
in vec3 vLit;
out vec4 fragColor;
void main() {
    fragColor = vec4(present(ambientTerm() + vLit), 1.0);
}
)glsl";

// Flat shading: a geometry shader lights each triangle once, at its centroid, with its geometric
// normal normalize((b - a) x (c - a)), and gives all its fragments that colour.
inline constexpr const char* kFlatVertex = R"glsl(
layout(location = 0) in vec3 aPosition;
out vec3 vWorldPos;
void main() {
    vWorldPos = lightingPosition(aPosition);
    gl_Position = toClip(aPosition);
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
    vec3 color = ambientTerm() + lighting(center, N, shadingView(center, V));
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
    fragColor = vec4(present(gColor), 1.0);
}
)glsl";

}  // namespace glsl_render
