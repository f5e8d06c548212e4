// An exported GLSL folder (docs/opengl.md, "## phongref-gl"), read and checked against every limit
// of the format before OpenGL sees any of it: the folder may come from a student, so each field is
// distrusted. Not for: anything OpenGL does (gl_draw.h) or what the uniforms mean (the host knows
// nothing of Phong).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "base/error.h"

namespace phongref::gl_host {

// The format's limits (docs/opengl.md, "## phongref-gl"): each bounds what a hostile folder can
// make the host allocate or loop over.
inline constexpr int64_t kMaxJsonBytes = int64_t(64) << 20;
inline constexpr int64_t kMaxShaderBytes = int64_t(1) << 20;
inline constexpr int64_t kMaxGeometryBytes = int64_t(1) << 31;
inline constexpr int kMaxImageSide = 16384;
inline constexpr int64_t kMaxImagePixels = int64_t(1) << 26;
inline constexpr size_t kMaxUniformsPerList = 4096;
inline constexpr size_t kMaxPasses = 1024;
inline constexpr size_t kMaxNameBytes = 256;

enum class UniformType { int_, float_, vec2, vec3, vec4, mat3, mat4 };

// One uniform of a list: its value converted to float32 (or int) once, as the format says.
struct UniformValue {
    std::string name;
    UniformType type = UniformType::float_;
    std::array<float, 16> f{};  // float .. mat4: the first components() numbers, matrices column-major
    int32_t i = 0;              // int
};
int components(UniformType t);             // 1, 1, 2, 3, 4, 9, 16
const char* type_name(UniformType t);      // as the JSON spells it

struct Attribute {
    std::string name;
    int components = 0;       // 1..4 float32
    int64_t offset_bytes = 0; // within the stride
};

struct Draw {
    int64_t first = 0, count = 0;  // vertices, multiples of 3
    std::vector<UniformValue> uniforms;
};

struct Pass {
    std::string name;  // one safe component: OUT/<name>.exr
    int channels = 3;  // 3: R G B; 1: Y (the red channel)
    std::vector<UniformValue> uniforms;
};

struct GlFolder {
    std::string vertex_source, fragment_source;
    std::string geometry;  // geometry.bin's bytes: vertex_count * stride float32, little-endian
    int width = 0, height = 0;
    int64_t vertex_count = 0, stride_bytes = 0;
    std::vector<Attribute> attributes;
    bool cull_back_faces = false;
    std::array<float, 4> clear_color{};
    std::vector<UniformValue> uniforms;  // set once per pass, before the pass's own
    std::vector<Draw> draws;
    std::vector<Pass> passes;
};

// Reads DIR/scene.gl.json, DIR/scene.vert, DIR/scene.frag and DIR/geometry.bin; the two shaders
// from shaders_dir instead when it is not empty (phongref-gl --shaders). Errors name the file and
// the place: "scene.gl.json: passes[2].name: ...", "geometry.bin: 1000 bytes, but ...".
Expected<GlFolder> read_gl_folder(const std::string& dir, const std::string& shaders_dir = "");

// The JSON part alone (for read_gl_folder, and for a test without files).
Expected<GlFolder> parse_gl_json(const std::string& text);

// Printable ASCII (0x20..0x7e), 1 to kMaxNameBytes bytes: what a uniform or attribute name may be.
bool is_printable_name(const std::string& name);

// Text from a driver or the folder made one printable-ASCII line: at most max_lines lines of at
// most 200 bytes each, joined by "; ", every other byte shown as '?'.
std::string printable_excerpt(const std::string& text, int max_lines);

}  // namespace phongref::gl_host
