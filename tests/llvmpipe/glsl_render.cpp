// glsl_render: a "student" renderer on another rasteriser. It draws phongref's own tessellation of
// a scene with OpenGL 3.3 core on Mesa's llvmpipe (software, headless: EGL's surfaceless
// platform, an RGBA32F framebuffer object), lit by the GLSL of shaders.h, and writes the image
// with phongref's write_image (8-bit sRGB PNG, or linear EXR). tests/llvmpipe_grade_test.cpp
// grades what it draws, so that the grader is shown to give full marks to correct renders that
// phongref's rasteriser did not make.
//
//   glsl_render SCENE OUT.png [--size WxH] [--shading phong|gouraud|flat] [--mistake NAME]...
//               [--samples N] [--allow-outside] [--verbose]
//
// --samples N draws into an N-sample framebuffer (llvmpipe's standard MSAA pattern, the shader
// run once per pixel), resolved to one value per pixel with glBlitFramebuffer, as a student's
// window with GLFW_SAMPLES would be.
//
// Mistakes (the GLSL line a student gets wrong; docs/mistakes.md): no-normalize,
// swapped-model (alias phong-for-blinn), unnormalised-half-vector, no-attenuation,
// highlight-behind. Every failure is one line on stderr and a non-zero exit: 2 bad command
// line, 3 scene, 4 OpenGL/EGL or output.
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
    std::set<std::string> mistakes;  // the MISTAKE_* defines
    int samples = 0;                 // > 0: multisampled framebuffer, resolved by glBlitFramebuffer
    bool allow_outside = false;      // files the scene names may lie outside its folder
    bool verbose = false;
};

const std::map<std::string, std::string> kMistakeDefines = {
    {"no-normalize", "MISTAKE_NO_NORMALIZE"},
    {"unnormalised-normal", "MISTAKE_NO_NORMALIZE"},
    {"swapped-model", "MISTAKE_SWAPPED_MODEL"},
    {"phong-for-blinn", "MISTAKE_SWAPPED_MODEL"},
    {"unnormalised-half-vector", "MISTAKE_UNNORMALISED_HALF_VECTOR"},
    {"no-attenuation", "MISTAKE_NO_ATTENUATION"},
    {"highlight-behind", "MISTAKE_HIGHLIGHT_BEHIND"},
};

const char* kUsage =
    "usage: glsl_render SCENE OUT.png [--size WxH] [--shading phong|gouraud|flat] [--samples N] [--mistake NAME]... "
    "[--allow-outside] [--verbose]";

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
            auto it = kMistakeDefines.find(m);
            if (it == kMistakeDefines.end())
                fail(2, "--mistake " + m + ": unknown (no-normalize, swapped-model, unnormalised-half-vector, no-attenuation, highlight-behind)");
            o.mistakes.insert(it->second);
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
    // phongref's Mat4 is row-major on column vectors: upload transposed into GLSL's column-major.
    void set(const std::string& name, const Mat4& m) const {
        float f[16];
        for (int i = 0; i < 16; ++i) f[i] = float(m.m[size_t(i)]);
        glUniformMatrix4fv(at(name), 1, GL_TRUE, f);
    }
};

void set_scene_uniforms(const Uniforms& u, const Scene& scene) {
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
};

GpuMesh upload(const WorldMesh& mesh) {
    GpuMesh g;
    g.material = mesh.material;
    std::vector<float> vertices;
    vertices.reserve(6 * mesh.positions.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        const Vec3& p = mesh.positions[i];
        const Vec3& n = mesh.normals[i];
        vertices.insert(vertices.end(), {p.x, p.y, p.z, n.x, n.y, n.z});
    }
    std::vector<uint32_t> indices;
    indices.reserve(3 * mesh.triangles.size());
    for (const auto& t : mesh.triangles) indices.insert(indices.end(), {t[0], t[1], t[2]});
    g.indices = GLsizei(indices.size());
    glGenVertexArrays(1, &g.vao);
    glBindVertexArray(g.vao);
    glGenBuffers(1, &g.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(vertices.size() * sizeof(float)), vertices.data(), GL_STATIC_DRAW);
    glGenBuffers(1, &g.ebo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, GLsizeiptr(indices.size() * sizeof(uint32_t)), indices.data(), GL_STATIC_DRAW);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(0));
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    glEnableVertexAttribArray(1);
    glBindVertexArray(0);
    check_gl("uploading a mesh");
    return g;
}

Image draw(const Scene& scene, ShadingMode mode, const std::set<std::string>& mistakes, int samples) {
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
    set_scene_uniforms(u, scene);
    check_gl("setting the scene's uniforms");

    // The assignment's mesh: phongref's tessellation, world space, unit vertex normals.
    std::vector<GpuMesh> meshes;
    for (const WorldMesh& m : tessellate(scene)) meshes.push_back(upload(m));
    for (const GpuMesh& g : meshes) {
        set_material_uniforms(u, scene.materials[size_t(g.material)]);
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

    // OpenGL's row 0 is the bottom one; phongref's images have row 0 at the top.
    Image image(w, h, 3);
    for (int y = 0; y < h; ++y) {
        const float* row = &rgba[size_t(h - 1 - y) * size_t(w) * 4];
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) image.at(x, y, c) = row[4 * x + c];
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
    const Image image = draw(scene, mode, o.mistakes, o.samples);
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
