// The independent shader class of shader_students.h: each bug as the lines a student writes in
// student_shaders/correct.{vert,frag}, and the folder writer. Not for: which bug is which name
// (student_mistakes.h) or grading (shader_rates.cpp).
#include "shader_students.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "base/text_file.h"
#include "student_mistakes.h"

namespace phongref {
namespace {

namespace fs = std::filesystem;

ShaderEdit frag(std::string from, std::string to) { return {false, std::move(from), std::move(to)}; }
ShaderEdit vert(std::string from, std::string to) { return {true, std::move(from), std::move(to)}; }

// Lines of correct.frag the edits replace (each occurs once there).
const char* kNormal = "    vec3 N = normalize(v_normal);\n";
const char* kFacing = "    if (dot(N, V) < 0.0) N = -N;    // two-sided: light the side the camera sees\n";
const char* kAmbientStart = "    vec3 ambientLight = u_ambient;\n";
const char* kLightLa = "        ambientLight += u_lights[i].La;\n";
const char* kAlpha = "    float alpha = u_material.shininess;\n";
const char* kDirectionalL = "            L = normalize(-u_lights[i].direction);\n";
const char* kPointL = "            L = normalize(toLight);\n";
const char* kAttenuation = "            attenuation = 1.0 / (k.x + k.y * dist + k.z * dist * dist);\n";
const char* kTheta = "                float theta = dot(-L, normalize(u_lights[i].spot_direction));\n";
const char* kCone = "                if (theta < cos(radians(u_lights[i].spot_cutoff))) continue;\n";
const char* kSpotPower = "                attenuation *= pow(max(theta, 0.0), u_lights[i].spot_exponent);\n";
const char* kNdotL = "        float NdotL = max(dot(N, L), 0.0);\n";
const char* kDiffuse = "        vec3 diffuse = u_material.kd * u_lights[i].Ld * NdotL;\n";
const char* kGate = "        if (NdotL > 0.0) {\n";
const char* kModel = "            if (u_material.model == 0) {\n";
const char* kReflect = "                vec3 R = reflect(-L, N);\n";
const char* kPhongPower = "                spec = pow(max(dot(R, V), 0.0), alpha);\n";
const char* kHalf = "                vec3 H = normalize(L + V);\n";
const char* kBlinnPower = "                spec = pow(max(dot(N, H), 0.0), alpha);\n";
const char* kSpecular = "        vec3 specular = u_material.ks * u_lights[i].Ls * spec;\n";
const char* kAmbient = "    vec3 ambient = u_material.ke + u_material.ka * ambientLight;\n";
const char* kWrite = "    frag_color = vec4(colour, 1.0);\n";
const char* kUniformEye = "uniform vec3 u_eye;\n";
// correct.vert's.
const char* kVertPosition = "    v_position = world.xyz;\n";
const char* kVertNormal = "    v_normal = u_normal_matrix * a_normal;\n";

std::string with(const char* line, const std::string& added) { return std::string(line) + added; }

// The edits of each bug of student_mistakes.h, by name.
std::vector<ShaderStudent> make_students() {
    std::vector<ShaderStudent> s = {
        {"correct", {}, "", ""},
        // The catalogue (docs/mistakes.md shows each line).
        {"unnormalised-normal", {frag(kNormal, "    vec3 N = v_normal;\n")}, "", ""},
        {"swapped-model", {frag(kModel, "            if (u_material.model == 1) {\n")}, "", ""},
        {"unnormalised-half-vector", {frag(kHalf, "                vec3 H = L + V;\n")}, "", ""},
        {"unclamped-n-dot-l", {frag(kNdotL, "        float NdotL = dot(N, L);\n")}, "", ""},
        {"highlight-behind", {frag(kGate, "        {\n")}, "", ""},
        // l from the light to the point, for every kind; the cone test turned with it, so the
        // student's spot lights still light their cone (the catalogue's variant keeps the cone).
        {"reversed-light",
         {frag(kDirectionalL, "            L = normalize(u_lights[i].direction);\n"),
          frag(kPointL, "            L = normalize(v_position - u_lights[i].position);\n"),
          frag(kTheta, "                float theta = dot(L, normalize(u_lights[i].spot_direction));\n")},
         "", ""},
        // The constant (0, 0, 1) of eye space (the direction to the viewer there), taken to the
        // world space the lighting is done in; the facing test above it keeps the true v.
        {"fixed-view-vector",
         {frag(kUniformEye, "uniform vec3 u_eye;\nuniform mat4 u_view;\n"),
          frag(kFacing, with(kFacing, "    V = transpose(mat3(u_view)) * vec3(0.0, 0.0, 1.0);   // V = (0, 0, 1) in eye space\n"))},
         "", ""},
        {"light-in-view-space",
         {frag(kUniformEye, "uniform vec3 u_eye;\nuniform mat4 u_view;\n"),
          frag(kDirectionalL, "            L = normalize(-mat3(u_view) * u_lights[i].direction);\n"),
          frag("            vec3 toLight = u_lights[i].position - v_position;\n",
               "            vec3 toLight = (u_view * vec4(u_lights[i].position, 1.0)).xyz - v_position;\n"),
          frag(kTheta, "                float theta = dot(-L, normalize(mat3(u_view) * u_lights[i].spot_direction));\n")},
         "", ""},
        {"no-attenuation", {frag(kAttenuation, "")}, "", ""},
        {"attenuated-ambient", {frag(kLightLa, ""), frag(kNdotL, with("        ambientLight += attenuation * u_lights[i].La;\n", kNdotL))}, "", ""},
        {"flat-normals", {frag(kNormal, "    vec3 N = normalize(cross(dFdx(v_position), dFdy(v_position)));\n")}, "", ""},
        {"gamma-missing", {}, "",
         "the host writes the linear colour and the grader encodes it (docs/shader-assignments.md): a shader cannot leave the encoding out"},
        {"gamma-twice", {frag(kWrite, "    frag_color = vec4(pow(colour, vec3(1.0 / 2.2)), 1.0);\n")}, "", ""},
        {"shininess-scaled", {frag(kAlpha, "    float alpha = 4.0 * u_material.shininess;\n")}, "", ""},
        {"ld-ls-swapped",
         {frag(kDiffuse, "        vec3 diffuse = u_material.kd * u_lights[i].Ls * NdotL;\n"),
          frag(kSpecular, "        vec3 specular = u_material.ks * u_lights[i].Ld * spec;\n")},
         "", ""},
        {"reflect-wrong-sign", {frag(kReflect, "                vec3 R = reflect(L, N);\n")}, "", ""},
        {"half-vector-minus-view", {frag(kHalf, "                vec3 H = normalize(L - V);\n")}, "", ""},
        {"per-vertex-lighting", {}, "per_vertex", ""},
        {"eye-space-world-lights",
         {vert(kVertPosition, "    v_position = (u_view * world).xyz;\n"),
          vert(kVertNormal, "    v_normal = mat3(u_view) * u_normal_matrix * a_normal;\n"),
          frag("    vec3 V = normalize(u_eye - v_position);\n", "    vec3 V = normalize(-v_position);   // the eye is at the origin\n")},
         "", ""},
        {"normals-model-matrix", {}, "",
         "the host's geometry is in world space with u_model and u_normal_matrix the identity (docs/shader-assignments.md): "
         "mat3(u_model) * a_normal is the right normal there"},
        {"ks-ignored", {frag(kSpecular, "        vec3 specular = u_lights[i].Ls * spec;\n")}, "", ""},
        {"spot-exponent-ignored", {frag(kSpotPower, "")}, "", ""},
        {"cutoff-as-angle", {frag(kCone, "                if (theta < radians(u_lights[i].spot_cutoff)) continue;\n")}, "", ""},
        {"specular-unclamped",
         {frag(kPhongPower, "                spec = pow(dot(R, V), alpha);\n"),
          frag(kBlinnPower, "                spec = pow(dot(N, H), alpha);\n")},
         "", ""},
        {"view-from-origin", {frag(kFacing, with(kFacing, "    V = normalize(-v_position);\n"))}, "", ""},
        {"emission-missing", {frag(kAmbient, "    vec3 ambient = u_material.ka * ambientLight;\n")}, "", ""},
        {"ambient-per-light",
         {frag(kAmbientStart, "    vec3 ambientLight = vec3(0.0);\n"), frag(kLightLa, "        ambientLight += u_ambient;\n")}, "", ""},
        {"power-law-2.2", {}, "",
         "the host's encoding is the assignment's (the sRGB curve or linear EXR), not the shader's: a shader cannot replace it by a power law"},
        // Held out: in no catalogue.
        {"light-unnormalised", {frag(kPointL, "            L = toLight;\n")}, "", ""},
        {"back-face-front-normal", {frag(kFacing, "")}, "", ""},
        {"kd-on-specular", {frag(kSpecular, "        vec3 specular = u_material.kd * u_lights[i].Ls * spec;\n")}, "", ""},
        {"ambient-doubled", {frag(kAmbient, with(kAmbient, "    ambient += u_material.ka * ambientLight;\n"))}, "", ""},
        {"directional-specular-negated",
         {frag(kGate, with(kGate, "            if (u_lights[i].type == 1) L = u_lights[i].direction;\n"))}, "", ""},
        {"diffuse-capped", {frag(kNdotL, "        float NdotL = clamp(dot(N, L), 0.0, 0.5);\n")}, "", ""},
        {"attenuation-d-squared", {frag(kAttenuation, "            attenuation = 1.0 / (dist * dist);\n")}, "", ""},
        {"shininess-integer", {frag(kAlpha, "    float alpha = float(int(u_material.shininess));\n")}, "", ""},
        {"half-vector-unnormalised-l",
         {frag(kHalf, "                vec3 H = normalize((u_lights[i].type == 1 ? L : u_lights[i].position - v_position) + V);\n")},
         "", ""},
    };
    return s;
}

std::string read_all(const std::string& path, bool& ok) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    ok = bool(f) || f.eof();
    return s.str();
}

}  // namespace

const std::vector<ShaderStudent>& shader_students() {
    static const std::vector<ShaderStudent> list = make_students();
    return list;
}

const ShaderStudent* find_shader_student(const std::string& name) {
    for (const ShaderStudent& s : shader_students())
        if (s.name == name) return &s;
    return nullptr;
}

Expected<bool> write_shader_student(const ShaderStudent& s, const std::string& shaders_dir, const std::string& folder) {
    if (!s.not_writable.empty()) return Error{s.name + ": cannot be written in the host interface: " + s.not_writable};
    const std::string pair = s.pair.empty() ? "correct" : s.pair;
    std::string text[2];  // vertex, fragment
    for (int k = 0; k < 2; ++k) {
        const std::string path = shaders_dir + "/" + pair + (k == 0 ? ".vert" : ".frag");
        bool ok = false;
        text[k] = read_all(path, ok);
        if (!ok || text[k].empty()) return Error{path + ": cannot read"};
    }
    for (const ShaderEdit& e : s.edits) {
        std::string& t = text[e.vertex ? 0 : 1];
        const size_t at = t.find(e.from);
        if (at == std::string::npos || t.find(e.from, at + 1) != std::string::npos)
            return Error{s.name + ": the edited line is not once in " + pair + (e.vertex ? ".vert" : ".frag") + ": " + one_line(e.from)};
        t.replace(at, e.from.size(), e.to);
    }
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec) return Error{folder + ": cannot create: " + ec.message()};
    for (int k = 0; k < 2; ++k) {
        auto w = write_text_file_atomically(folder + (k == 0 ? "/student.vert" : "/student.frag"), text[k]);
        if (!w) return w.error();
    }
    return true;
}

}  // namespace phongref
