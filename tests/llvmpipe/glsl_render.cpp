// glsl_render: a "student" renderer on another rasteriser. It draws phongref's own tessellation of
// a scene with OpenGL 3.3 core on Mesa's llvmpipe (software, headless: EGL's surfaceless
// platform, an RGBA32F framebuffer object), lit by the GLSL of shaders.h, and writes the image
// with phongref's write_image (8-bit sRGB PNG, or linear EXR). tests/llvmpipe_grade_test.cpp
// grades what it draws, so that the grader is shown to give full marks to correct renders that
// phongref's rasteriser did not make.
//
//   glsl_render SCENE OUT.png [--size WxH] [--shading phong|gouraud|flat] [--mistake NAME]...
//               [--samples N] [--shift DX,DY] [--mirror] [--spot-factor] [--allow-outside] [--verbose]
//
// --samples N draws into an N-sample framebuffer (llvmpipe's standard MSAA pattern, the shader
// run once per pixel), resolved to one value per pixel with glBlitFramebuffer, as a student's
// window with GLFW_SAMPLES would be. llvmpipe offers at most 4; --samples 16 draws four 4-sample
// passes, each moved by an eighth of a pixel diagonally, and averages them (an accumulation buffer).
// --shift DX,DY moves the whole image by DX, DY pixels (x right, y down): 1,0 is a render one
// pixel off, 0.5,0.5 one that samples at pixel corners instead of centres. --mirror draws the
// scene mirrored in x and y and mirrors the image back: the same pixel centres, with GL's
// top-left fill rule acting as a bottom-right one (ties on shared edges go the other way).
// --spot-factor writes a spot light's cone as a factor, 0 outside it, that multiplies the
// light's terms (`spot * (diffuse + specular)`, the OpenGL 1.x form) instead of skipping the light
// there (`continue`): the same image unless the terms are NaN (specular-unclamped).
//
// Mistakes: --mistake NAME writes the GLSL line a student gets wrong instead of the right one
// (student_mistakes.h lists the names: the catalogue's of docs/mistakes.md, and a held-out set
// that is in no catalogue). The output is what a student's 8-bit window holds: NaN stored as 0
// and values clamped to [0, 1] per fragment (shaders.h, present()). Every failure is one line on
// stderr and a non-zero exit: 2 bad command line, 3 scene, 4 OpenGL/EGL or output.
#include <EGL/egl.h>
#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "image/image.h"
#include "scene/camera.h"
#include "scene/import_scene.h"
#include "scene/tessellate.h"
#include "shaders.h"
#include "student_mistakes.h"

namespace {

using namespace phongref;

struct Failure {
    int code;
    std::string message;
};

[[noreturn]] void fail(int code, const std::string& message) { throw Failure{code, message}; }

struct Options {
    std::string scene, output;
    int width = 0, height = 0;  // 0: the scene's
    std::optional<ShadingMode> shading;
    std::set<std::string> mistakes;  // the MISTAKE_* and HELD_OUT_* defines, and SPOT_AS_FACTOR
    int samples = 0;                 // > 0: multisampled framebuffer, resolved by glBlitFramebuffer
    double shift_x = 0, shift_y = 0; // the image moved by this many pixels
    bool mirror = false;             // drawn mirrored in x and y (the other fill rule)
    bool plain_window = false;       // a mistake writes into a framebuffer that does not sRGB-encode
    bool allow_outside = false;      // files the scene names may lie outside its folder
    bool verbose = false;
};

const char* kUsage =
    "usage: glsl_render SCENE OUT.png [--size WxH] [--shading phong|gouraud|flat] [--samples N] [--mistake NAME]... "
    "[--shift DX,DY] [--mirror] [--spot-factor] [--allow-outside] [--verbose]";

std::string mistake_names() {
    std::string all;
    for (const glsl_render::StudentMistake& m : glsl_render::student_mistakes()) all += (all.empty() ? "" : ", ") + m.name;
    return all;
}

Options parse(int argc, char** argv) {
    Options o;
    std::vector<std::string> positional;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) fail(2, a + " needs a value; " + kUsage);
            return argv[++i];
        };
        if (a == "--mistake") {
            const std::string m = value();
            const glsl_render::StudentMistake* found = glsl_render::find_student_mistake(m);
            if (!found) fail(2, "--mistake " + m + ": unknown (" + mistake_names() + ")");
            o.mistakes.insert(found->define);
            o.plain_window = o.plain_window || found->plain_window;
        } else if (a == "--size") {
            const std::string s = value();
            int w = 0, h = 0;
            char x = 0, extra = 0;
            if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || x != 'x' || w < 1 || h < 1 ||
                w > kMaxImageSide || h > kMaxImageSide)
                fail(2, "--size " + s + ": expected WxH, each 1 to " + std::to_string(kMaxImageSide));
            o.width = w;
            o.height = h;
        } else if (a == "--shading") {
            const std::string s = value();
            if (s == "phong") o.shading = ShadingMode::phong;
            else if (s == "gouraud") o.shading = ShadingMode::gouraud;
            else if (s == "flat") o.shading = ShadingMode::flat;
            else fail(2, "--shading " + s + ": expected phong, gouraud or flat");
        } else if (a == "--samples") {
            const std::string s = value();
            char extra = 0;
            if (std::sscanf(s.c_str(), "%d%c", &o.samples, &extra) != 1 || o.samples < 0 || o.samples > 64)
                fail(2, "--samples " + s + ": expected 0 (none) to 64");
        } else if (a == "--shift") {
            const std::string s = value();
            char comma = 0, extra = 0;
            if (std::sscanf(s.c_str(), "%lf%c%lf%c", &o.shift_x, &comma, &o.shift_y, &extra) != 3 || comma != ',' ||
                !(std::abs(o.shift_x) <= 16) || !(std::abs(o.shift_y) <= 16))
                fail(2, "--shift " + s + ": expected DX,DY in pixels, each -16 to 16");
        } else if (a == "--mirror") {
            o.mirror = true;
        } else if (a == "--spot-factor") {
            o.mistakes.insert("SPOT_AS_FACTOR");
        } else if (a == "--allow-outside") {
            o.allow_outside = true;
        } else if (a == "--verbose") {
            o.verbose = true;
        } else if (a == "--help" || a == "-h") {
            std::puts(kUsage);
            std::exit(0);
        } else if (!a.empty() && a[0] == '-') {
            fail(2, "unknown option " + a + "; " + kUsage);
        } else {
            positional.push_back(a);
        }
    }
    if (positional.size() != 2) fail(2, kUsage);
    o.scene = positional[0];
    o.output = positional[1];
    return o;
}

bool has_extension(const char* list, const char* name) {
    if (!list) return false;
    const size_t n = std::strlen(name);
    for (const char* p = list; (p = std::strstr(p, name)); p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
    return false;
}

const char* egl_error_name(EGLint e) {
    switch (e) {
        case EGL_SUCCESS: return "EGL_SUCCESS";
        case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
        case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
        case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
        case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
        case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
        case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
        case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
        case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
        case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
        case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
        default: return "EGL error";
    }
}

[[noreturn]] void fail_egl(const std::string& what) {
    const EGLint e = eglGetError();
    char code[32];
    std::snprintf(code, sizeof code, " (0x%04x)", unsigned(e));
    fail(4, "EGL: " + what + ": " + egl_error_name(e) + code);
}

// A headless desktop OpenGL 3.3 core context on Mesa's software rasteriser, current on this
// thread with no surface (EGL_KHR_surfaceless_context); the image goes to an FBO.
class GlContext {
public:
    GlContext() {
        // Software rendering, whatever devices the machine has; left as the caller set them.
        setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0);
        setenv("GALLIUM_DRIVER", "llvmpipe", 0);
        const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
        if (!has_extension(client, "EGL_MESA_platform_surfaceless"))
            fail(4, "EGL: no EGL_MESA_platform_surfaceless (is Mesa's libegl-mesa0 installed?); client extensions: " +
                        std::string(client ? client : "none"));
        auto get_platform_display =
            reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(eglGetProcAddress("eglGetPlatformDisplayEXT"));
        if (!get_platform_display) fail(4, "EGL: no eglGetPlatformDisplayEXT");
        display_ = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
        if (display_ == EGL_NO_DISPLAY) fail_egl("no surfaceless display");
        EGLint major = 0, minor = 0;
        if (!eglInitialize(display_, &major, &minor)) {
            display_ = EGL_NO_DISPLAY;
            fail_egl("eglInitialize on the surfaceless platform failed");
        }
        const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
        if (!has_extension(ext, "EGL_KHR_surfaceless_context")) fail(4, "EGL: the display has no EGL_KHR_surfaceless_context");
        if (!eglBindAPI(EGL_OPENGL_API)) fail_egl("eglBindAPI(EGL_OPENGL_API)");
        EGLConfig config = EGL_NO_CONFIG_KHR;
        if (!has_extension(ext, "EGL_KHR_no_config_context")) {
            const EGLint want[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
            EGLint count = 0;
            if (!eglChooseConfig(display_, want, &config, 1, &count) || count < 1) fail_egl("no config for desktop OpenGL");
        }
        const EGLint attributes[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
        context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, attributes);
        if (context_ == EGL_NO_CONTEXT) fail_egl("no OpenGL 3.3 core context");
        if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) fail_egl("eglMakeCurrent");
        auto str = [](GLenum e) {
            const GLubyte* s = glGetString(e);
            return std::string(s ? reinterpret_cast<const char*>(s) : "?");
        };
        renderer_ = str(GL_RENDERER);
        version_ = str(GL_VERSION);
        egl_version_ = std::to_string(major) + "." + std::to_string(minor);
        // The point of this program is a second rasteriser: a hardware driver would be a third,
        // and llvmpipe is what the test asks for.
        if (renderer_.find("llvmpipe") == std::string::npos)
            fail(4, "OpenGL renderer is '" + renderer_ + "', not Mesa's llvmpipe (GALLIUM_DRIVER=llvmpipe)");
    }
    ~GlContext() {
        if (display_ == EGL_NO_DISPLAY) return;
        eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
        eglReleaseThread();
        // No eglTerminate: the process ends right after, and terminating unloads Mesa's driver
        // with a few blocks still pointed to only from its unmapped data, which LeakSanitizer
        // (the debug-asan preset) then reports as leaks of an unknown module.
    }
    GlContext(const GlContext&) = delete;
    GlContext& operator=(const GlContext&) = delete;
    const std::string& renderer() const { return renderer_; }
    const std::string& version() const { return version_; }
    const std::string& egl_version() const { return egl_version_; }

private:
    EGLDisplay display_ = EGL_NO_DISPLAY;
    EGLContext context_ = EGL_NO_CONTEXT;
    std::string renderer_, version_, egl_version_;
};

void check_gl(const char* where) {
    const GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        char code[16];
        std::snprintf(code, sizeof code, "0x%04x", unsigned(e));
        fail(4, std::string("OpenGL error ") + code + " in " + where);
    }
}

GLuint compile(GLenum stage, const char* stage_name, const std::string& source) {
    const GLuint s = glCreateShader(stage);
    const char* text = source.c_str();
    glShaderSource(s, 1, &text, nullptr);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        GLint n = 0;
        glGetShaderiv(s, GL_INFO_LOG_LENGTH, &n);
        std::string log(size_t(std::max(n, 1)), '\0');
        glGetShaderInfoLog(s, n, nullptr, log.data());
        fail(4, std::string(stage_name) + " shader does not compile: " + one_line(log.c_str()));
    }
    return s;
}

GLuint link_program(ShadingMode mode, int max_lights, const std::set<std::string>& mistakes) {
    std::string header = "#version 330 core\n#define MAX_LIGHTS " + std::to_string(max_lights) + "\n";
    for (const std::string& m : mistakes) header += "#define " + m + " 1\n";
    header += glsl_render::kLighting;
    std::vector<GLuint> shaders;
    switch (mode) {
        case ShadingMode::phong:
            shaders.push_back(compile(GL_VERTEX_SHADER, "vertex", header + glsl_render::kPhongVertex));
            shaders.push_back(compile(GL_FRAGMENT_SHADER, "fragment", header + glsl_render::kPhongFragment));
            break;
        case ShadingMode::gouraud:
            shaders.push_back(compile(GL_VERTEX_SHADER, "vertex", header + glsl_render::kGouraudVertex));
            shaders.push_back(compile(GL_FRAGMENT_SHADER, "fragment", header + glsl_render::kGouraudFragment));
            break;
        case ShadingMode::flat:
            shaders.push_back(compile(GL_VERTEX_SHADER, "vertex", header + glsl_render::kFlatVertex));
            shaders.push_back(compile(GL_GEOMETRY_SHADER, "geometry", header + glsl_render::kFlatGeometry));
            shaders.push_back(compile(GL_FRAGMENT_SHADER, "fragment", header + glsl_render::kFlatFragment));
            break;
    }
    const GLuint p = glCreateProgram();
    for (GLuint s : shaders) glAttachShader(p, s);
    glBindFragDataLocation(p, 0, "fragColor");
    glLinkProgram(p);
    for (GLuint s : shaders) glDeleteShader(s);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        GLint n = 0;
        glGetProgramiv(p, GL_INFO_LOG_LENGTH, &n);
        std::string log(size_t(std::max(n, 1)), '\0');
        glGetProgramInfoLog(p, n, nullptr, log.data());
        fail(4, "program does not link: " + one_line(log.c_str()));
    }
    return p;
}

// Uniform setters by name; a uniform the compiler optimised away (location -1) is skipped, as
// glUniform* does itself.
struct Uniforms {
    GLuint program;
    GLint at(const std::string& name) const { return glGetUniformLocation(program, name.c_str()); }
    void set(const std::string& name, Vec3d v) const { glUniform3f(at(name), float(v.x), float(v.y), float(v.z)); }
    void set(const std::string& name, Rgbd c) const { glUniform3f(at(name), float(c.r), float(c.g), float(c.b)); }
    void set(const std::string& name, double x) const { glUniform1f(at(name), float(x)); }
    void set_int(const std::string& name, int x) const { glUniform1i(at(name), x); }
    void set_vec2(const std::string& name, double x, double y) const { glUniform2f(at(name), float(x), float(y)); }
    void set_mat3(const std::string& name, const Mat4& m) const {
        float f[9];
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) f[3 * r + c] = float(m(r, c));
        glUniformMatrix3fv(at(name), 1, GL_TRUE, f);
    }
    // phongref's Mat4 is row-major on column vectors: upload transposed into GLSL's column-major.
    void set(const std::string& name, const Mat4& m) const {
        float f[16];
        for (int i = 0; i < 16; ++i) f[i] = float(m.m[size_t(i)]);
        glUniformMatrix4fv(at(name), 1, GL_TRUE, f);
    }
};

void set_scene_uniforms(const Uniforms& u, const Scene& scene, const Options& o, double shift_x, double shift_y) {
    // NDC spans 2 over the image's width: a pixel is 2 / w; image y runs down, NDC y up.
    u.set_vec2("uClipScale", o.mirror ? -1 : 1, o.mirror ? -1 : 1);
    u.set_vec2("uClipShift", 2 * shift_x / scene.camera.width, -2 * shift_y / scene.camera.height);
    u.set_int("uUnormWindow", lower_extension(o.output) == ".png" ? 1 : 0);
    const Camera& cam = scene.camera;
    u.set("uView", view_matrix(cam));
    u.set("uProjection", projection_matrix(cam));
    const CameraFrame frame = camera_frame(cam);
    u.set("uEye", cam.eye);
    u.set_int("uOrtho", std::holds_alternative<OrthographicCamera>(cam.projection) ? 1 : 0);
    u.set("uViewDir", -frame.forward);
    u.set_int("uTwoSided", scene.two_sided ? 1 : 0);
    u.set("uGlobalAmbient", scene.ambient);
    u.set_int("uLightCount", int(scene.lights.size()));
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const Light& light = scene.lights[i];
        const std::string L = "uLights[" + std::to_string(i) + "].";
        u.set(L + "La", light.colours.La);
        u.set(L + "Ld", light.colours.Ld);
        u.set(L + "Ls", light.colours.Ls);
        if (const auto* p = std::get_if<PointLight>(&light.kind)) {
            u.set_int(L + "type", 0);
            u.set(L + "position", p->position);
            u.set(L + "attenuation", Vec3d{p->attenuation.a, p->attenuation.b, p->attenuation.c});
        } else if (const auto* d = std::get_if<DirectionalLight>(&light.kind)) {
            u.set_int(L + "type", 1);
            u.set(L + "direction", d->direction);
        } else {
            const auto& s = std::get<SpotLight>(light.kind);
            u.set_int(L + "type", 2);
            u.set(L + "position", s.position);
            u.set(L + "direction", s.direction);
            u.set(L + "attenuation", Vec3d{s.attenuation.a, s.attenuation.b, s.attenuation.c});
            u.set(L + "cosCutoff", std::cos(s.cutoff * 3.14159265358979323846 / 180.0));
            u.set(L + "cutoff", s.cutoff * 3.14159265358979323846 / 180.0);
            u.set(L + "exponent", s.exponent);
        }
    }
}

void set_material_uniforms(const Uniforms& u, const Material& m) {
    u.set("uMaterial.ka", m.ka);
    u.set("uMaterial.kd", m.kd);
    u.set("uMaterial.ks", m.ks);
    u.set("uMaterial.ke", m.ke);
    u.set("uMaterial.shininess", m.shininess);
    u.set_int("uMaterial.blinn", m.model == SpecularModel::blinn_phong ? 1 : 0);
}

struct GpuMesh {
    GLuint vao = 0, vbo = 0, ebo = 0;
    GLsizei indices = 0;
    int material = 0;
    Mat4 model;  // the object's transform
};

// The vertex buffer holds the world normal phongref's tessellation made (the inverse transpose
// of the model matrix applied) and, for normals-model-matrix, the object-space normal it came
// from: n_world is along M^-T n_object, so n_object is along M^T n_world.
// face_normals: flat-normals where the lighting is per vertex (Gouraud), the student's other way
// of writing it (docs/mistakes.md): three vertices per face, each with the face's normal
// normalize((b - a) x (c - a)) turned to the side its vertex normals face. A vertex shader has no
// dFdx; the fragment shader's form is shaders.h's.
GpuMesh upload(const WorldMesh& mesh, const Mat4& model, bool face_normals) {
    GpuMesh g;
    g.material = mesh.material;
    g.model = model;
    std::vector<float> vertices;
    std::vector<uint32_t> indices;
    auto vertex = [&](uint32_t i, Vec3 n) {
        const Vec3& p = mesh.positions[i];
        double o[3];
        for (int c = 0; c < 3; ++c) o[c] = model(0, c) * n.x + model(1, c) * n.y + model(2, c) * n.z;
        const double len = std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
        const double k = len > 0 ? 1 / len : 0;
        indices.push_back(uint32_t(vertices.size() / 9));
        vertices.insert(vertices.end(), {p.x, p.y, p.z, n.x, n.y, n.z, float(o[0] * k), float(o[1] * k), float(o[2] * k)});
    };
    if (face_normals) {
        for (const auto& t : mesh.triangles) {
            const Vec3 &a = mesh.positions[t[0]], &b = mesh.positions[t[1]], &c = mesh.positions[t[2]];
            Vec3 f = cross(b - a, c - a);
            const float len = length(f);
            f = len > 0 ? f / len : Vec3{0, 0, 0};
            if (dot(f, mesh.normals[t[0]] + mesh.normals[t[1]] + mesh.normals[t[2]]) < 0) f = -f;
            for (int k = 0; k < 3; ++k) vertex(t[size_t(k)], f);
        }
    } else {
        for (uint32_t i = 0; i < uint32_t(mesh.positions.size()); ++i) vertex(i, mesh.normals[i]);
        indices.clear();
        for (const auto& t : mesh.triangles) indices.insert(indices.end(), {t[0], t[1], t[2]});
    }
    g.indices = GLsizei(indices.size());
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vertices.size() * sizeof(float)), vertices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &g.ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * sizeof(uint32_t)), indices.data(), GL_STATIC_DRAW);
    for (GLuint a = 0; a < 3; ++a) {
        glVertexAttribPointer(a, 3, GL_FLOAT, GL_FALSE, 9 * sizeof(float), reinterpret_cast<void*>(3 * a * sizeof(float)));
        glEnableVertexAttribArray(a);
    }
    glBindVertexArray(0);
    check_gl("uploading a mesh");
    return g;
}

// One pass: the scene drawn with `samples` samples (0: none), the image moved by (shift_x,
// shift_y) pixels; the linear values the framebuffer holds, row 0 at the top.
Image draw(const Scene& scene, ShadingMode mode, const Options& o, int samples, double shift_x, double shift_y) {
    const std::set<std::string>& mistakes = o.mistakes;
    const int w = scene.camera.width, h = scene.camera.height;
    GLint max_size = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    if (w > max_size || h > max_size)
        fail(4, "image " + std::to_string(w) + "x" + std::to_string(h) + " exceeds GL_MAX_RENDERBUFFER_SIZE " + std::to_string(max_size));

    // The framebuffer drawn into: RGBA32F colour and 32-bit float depth, multisampled or not.
    auto make_framebuffer = [&](int count, bool with_depth, GLuint& fbo, GLuint& colour, GLuint& depth) {
        glGenFramebuffers(1, &fbo);
        glBindFramebuffer(GL_FRAMEBUFFER, fbo);
        glGenRenderbuffers(1, &colour);
        glBindRenderbuffer(GL_RENDERBUFFER, colour);
        glRenderbufferStorageMultisample(GL_RENDERBUFFER, count, GL_RGBA32F, w, h);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colour);
        if (with_depth) {
            glGenRenderbuffers(1, &depth);
            glBindRenderbuffer(GL_RENDERBUFFER, depth);
            glRenderbufferStorageMultisample(GL_RENDERBUFFER, count, GL_DEPTH_COMPONENT32F, w, h);
            glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
        }
        const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
        if (status != GL_FRAMEBUFFER_COMPLETE) {
            char code[16];
            std::snprintf(code, sizeof code, "0x%04x", unsigned(status));
            fail(4, "framebuffer with RGBA32F colour (" + std::to_string(count) + " samples) is incomplete: " + code);
        }
        check_gl("creating the framebuffer");
    };
    if (samples > 0) {
        GLint max_samples = 0;
        glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
        if (samples > max_samples) fail(4, std::to_string(samples) + " samples asked, GL_MAX_SAMPLES is " + std::to_string(max_samples));
    }
    GLuint fbo = 0, colour = 0, depth = 0, resolved_fbo = 0, resolved = 0, no_depth = 0;
    make_framebuffer(samples, true, fbo, colour, depth);
    if (samples > 0) make_framebuffer(0, false, resolved_fbo, resolved, no_depth);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);

    glViewport(0, 0, w, h);
    glDisable(GL_DITHER);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);  // of two fragments at equal depth the first drawn stays, as phongref
    if (samples > 0) glEnable(GL_MULTISAMPLE);
    if (scene.two_sided) {
        glDisable(GL_CULL_FACE);
    } else {
        glEnable(GL_CULL_FACE);  // front faces counter-clockwise in NDC, as phongref's
        glFrontFace(GL_CCW);
        glCullFace(GL_BACK);
    }
    glClearColor(0, 0, 0, 0);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);

    const GLuint program = link_program(mode, std::max<int>(1, int(scene.lights.size())), mistakes);
    glUseProgram(program);
    const Uniforms u{program};
    set_scene_uniforms(u, scene, o, shift_x, shift_y);
    check_gl("setting the scene's uniforms");

    // The assignment's mesh: phongref's tessellation, world space, unit vertex normals.
    std::vector<GpuMesh> meshes;
    const bool face_normals = mode == ShadingMode::gouraud && mistakes.count("MISTAKE_FLAT_NORMALS");
    for (const WorldMesh& m : tessellate(scene))
        meshes.push_back(upload(m, scene.objects[size_t(m.object)].transform, face_normals));
    for (const GpuMesh& g : meshes) {
        set_material_uniforms(u, scene.materials[size_t(g.material)]);
        u.set_mat3("uModel", g.model);
        glBindVertexArray(g.vao);
        glDrawElements(GL_TRIANGLES, g.indices, GL_UNSIGNED_INT, nullptr);
    }
    check_gl("drawing");

    if (samples > 0) {
        // The resolve: the average of each pixel's samples.
        glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolved_fbo);
        glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
        glBindFramebuffer(GL_FRAMEBUFFER, resolved_fbo);
        check_gl("resolving the samples");
    }
    std::vector<float> rgba(size_t(w) * size_t(h) * 4);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, rgba.data());
    check_gl("reading the image back");

    // OpenGL's row 0 is the bottom one; phongref's images have row 0 at the top. A mirrored
    // draw is mirrored back: its GL row y is image row y, its column x image column w - 1 - x.
    Image image(w, h, 3);
    for (int y = 0; y < h; ++y) {
        const float* row = &rgba[size_t(o.mirror ? y : h - 1 - y) * size_t(w) * 4];
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) image.at(x, y, c) = row[4 * (o.mirror ? w - 1 - x : x) + c];
    }

    for (GpuMesh& g : meshes) {
        glDeleteVertexArrays(1, &g.vao);
        glDeleteBuffers(1, &g.vbo);
        glDeleteBuffers(1, &g.ebo);
    }
    glDeleteProgram(program);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    for (GLuint r : {colour, depth, resolved})
        if (r) glDeleteRenderbuffers(1, &r);
    for (GLuint f : {fbo, resolved_fbo})
        if (f) glDeleteFramebuffers(1, &f);
    return image;
}

int run(int argc, char** argv) {
    const Options o = parse(argc, argv);
    ImportOptions io;
    io.allow_outside = o.allow_outside;  // as phongref's --allow-outside
    auto imported = import_scene(o.scene, io);
    if (!imported) fail(3, imported.error().message);
    Scene scene = std::move(imported->scene);
    if (o.width > 0) {
        scene.camera.width = o.width;
        scene.camera.height = o.height;
    }
    const ShadingMode mode = o.shading.value_or(scene.shading);

    GlContext gl;
    if (o.verbose)
        std::printf("glsl_render: EGL %s, %s, %s\n", gl.egl_version().c_str(), gl.renderer().c_str(), gl.version().c_str());
    GLint max_samples = 0;
    glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
    Image image;
    if (o.samples == 16 && max_samples < 16) {
        // Four 4-sample passes averaged: 16 samples. llvmpipe's 4 sit on a quarter-pixel grid
        // (offsets 1/8, 3/8, 5/8, 7/8 per axis), so moves of +-1/8 keep all 16 inside the pixel.
        const double q[4][2] = {{-0.125, -0.125}, {0.125, -0.125}, {-0.125, 0.125}, {0.125, 0.125}};
        for (int k = 0; k < 4; ++k) {
            const Image pass = draw(scene, mode, o, 4, o.shift_x + q[k][0], o.shift_y + q[k][1]);
            if (k == 0) image = Image(pass.width(), pass.height(), 3);
            for (int y = 0; y < pass.height(); ++y)
                for (int x = 0; x < pass.width(); ++x)
                    for (int c = 0; c < 3; ++c) image.at(x, y, c) += 0.25f * pass.at(x, y, c);
        }
    } else {
        image = draw(scene, mode, o, o.samples, o.shift_x, o.shift_y);
    }
    if (o.plain_window && lower_extension(o.output) == ".png") {
        // A plain window stores the value as the 8-bit code itself; write_image sRGB-encodes,
        // so it is given the value whose encoding that code is.
        for (int y = 0; y < image.height(); ++y)
            for (int x = 0; x < image.width(); ++x)
                for (int c = 0; c < 3; ++c) image.at(x, y, c) = srgb_decode(image.at(x, y, c));
    }
    auto written = write_image(o.output, image);
    if (!written) fail(4, written.error().message);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const Failure& f) {
        std::fprintf(stderr, "glsl_render: %s\n", f.message.c_str());
        return f.code;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "glsl_render: %s\n", e.what());
        return 4;
    }
}
