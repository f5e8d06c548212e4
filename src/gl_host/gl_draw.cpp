#include "gl_host/gl_draw.h"

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <utility>

namespace phongref::gl_host {

namespace {

// The driver's messages quoted in one error line: a few lines are enough to find the first
// error, and a log of 10^5 lines (a hostile shader's) must not become a page.
constexpr int kLogLines = 4;
constexpr GLint kMaxLogBytes = 1 << 16;

std::string hex(unsigned v) {
    char s[16];
    std::snprintf(s, sizeof s, "0x%04x", v);
    return s;
}

// The first OpenGL error since the last call (and the queue emptied), or none.
Expected<bool> gl_ok(const std::string& where) {
    GLenum first = GL_NO_ERROR;
    for (GLenum e; (e = glGetError()) != GL_NO_ERROR;)
        if (first == GL_NO_ERROR) first = e;
    if (first == GL_NO_ERROR) return true;
    const char* name = first == GL_OUT_OF_MEMORY ? "GL_OUT_OF_MEMORY"
                       : first == GL_INVALID_OPERATION ? "GL_INVALID_OPERATION"
                       : first == GL_INVALID_VALUE ? "GL_INVALID_VALUE"
                       : first == GL_INVALID_ENUM ? "GL_INVALID_ENUM"
                       : "OpenGL error";
    return Error{"OpenGL " + std::string(name) + " (" + hex(first) + ") " + where};
}

Expected<GLuint> compile(GLenum stage, const char* file, const std::string& source) {
    const GLuint s = glCreateShader(stage);
    const char* text = source.data();
    const GLint length = GLint(source.size());  // with the length: the text need not end in NUL
    glShaderSource(s, 1, &text, &length);
    glCompileShader(s);
    GLint ok = 0, n = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (ok) return s;
    glGetShaderiv(s, GL_INFO_LOG_LENGTH, &n);
    std::string log(size_t(std::clamp(n, 1, kMaxLogBytes)), '\0');
    glGetShaderInfoLog(s, GLsizei(log.size()), nullptr, log.data());
    glDeleteShader(s);
    log.resize(std::strlen(log.c_str()));
    return Error{std::string(file) + " does not compile: " + printable_excerpt(log, kLogLines)};
}

Expected<bool> link(const GlFolder& f, GLuint program) {
    GLint max_attributes = 0;
    glGetIntegerv(GL_MAX_VERTEX_ATTRIBS, &max_attributes);
    if (f.attributes.size() > size_t(max_attributes))
        return Error{"scene.gl.json: attributes: " + std::to_string(f.attributes.size()) + " attributes, the driver takes " +
                     std::to_string(max_attributes)};
    auto vert = compile(GL_VERTEX_SHADER, "scene.vert", f.vertex_source);
    if (!vert) return vert.error();
    auto frag = compile(GL_FRAGMENT_SHADER, "scene.frag", f.fragment_source);
    if (!frag) {
        glDeleteShader(*vert);
        return frag.error();
    }
    glAttachShader(program, *vert);
    glAttachShader(program, *frag);
    for (size_t k = 0; k < f.attributes.size(); ++k) glBindAttribLocation(program, GLuint(k), f.attributes[k].name.c_str());
    glBindFragDataLocation(program, 0, "frag_color");
    // A name GL reserves ("gl_..."): refused here, before the link would hide it.
    if (auto ok = gl_ok("binding the attributes' names (a name starting with gl_?)"); !ok) return ok;
    glLinkProgram(program);
    glDeleteShader(*vert);
    glDeleteShader(*frag);
    GLint ok = 0, n = 0;
    glGetProgramiv(program, GL_LINK_STATUS, &ok);
    if (ok) return gl_ok("linking the program");
    glGetProgramiv(program, GL_INFO_LOG_LENGTH, &n);
    std::string log(size_t(std::clamp(n, 1, kMaxLogBytes)), '\0');
    glGetProgramInfoLog(program, GLsizei(log.size()), nullptr, log.data());
    log.resize(std::strlen(log.c_str()));
    return Error{"the program does not link: " + printable_excerpt(log, kLogLines)};
}

GLenum gl_type(UniformType t) {
    switch (t) {
        case UniformType::int_: return GL_INT;
        case UniformType::float_: return GL_FLOAT;
        case UniformType::vec2: return GL_FLOAT_VEC2;
        case UniformType::vec3: return GL_FLOAT_VEC3;
        case UniformType::vec4: return GL_FLOAT_VEC4;
        case UniformType::mat3: return GL_FLOAT_MAT3;
        case UniformType::mat4: return GL_FLOAT_MAT4;
    }
    return GL_NONE;
}

std::string glsl_type_name(GLenum t) {
    for (UniformType u : {UniformType::int_, UniformType::float_, UniformType::vec2, UniformType::vec3, UniformType::vec4,
                          UniformType::mat3, UniformType::mat4})
        if (gl_type(u) == t) return type_name(u);
    switch (t) {
        case GL_BOOL: return "bool";
        case GL_UNSIGNED_INT: return "uint";
        case GL_INT_VEC2: return "ivec2";
        case GL_INT_VEC3: return "ivec3";
        case GL_FLOAT_MAT2: return "mat2";
        default: return "GL type " + hex(t);
    }
}

// The program's active uniforms by name, as glGetActiveUniform lists them: an array's first
// element as "a[0]" (its other elements have locations but no entry of their own).
std::map<std::string, GLenum> active_uniforms(GLuint program) {
    std::map<std::string, GLenum> types;
    GLint count = 0, longest = 0;
    glGetProgramiv(program, GL_ACTIVE_UNIFORMS, &count);
    glGetProgramiv(program, GL_ACTIVE_UNIFORM_MAX_LENGTH, &longest);
    std::string name(size_t(std::max(longest, 1)), '\0');
    for (GLint k = 0; k < count; ++k) {
        GLsizei length = 0;
        GLint size = 0;
        GLenum type = GL_NONE;
        glGetActiveUniform(program, GLuint(k), GLsizei(name.size()), &length, &size, &type, name.data());
        types[name.substr(0, size_t(std::max(length, 0)))] = type;
    }
    return types;
}

GLenum declared_type(const std::map<std::string, GLenum>& types, const std::string& name) {
    if (auto it = types.find(name); it != types.end()) return it->second;
    if (auto it = types.find(name + "[0]"); it != types.end()) return it->second;  // "a" for the array a[]
    if (!name.empty() && name.back() == ']') {                                     // "a[3]": a's element type
        if (auto it = types.find(name.substr(0, name.rfind('[')) + "[0]"); it != types.end()) return it->second;
    }
    return GL_NONE;
}

// A name's location and declared type, looked up once per job: the same material uniforms
// recur in every draw, and a scene may have 10^5 draws.
struct NameInfo {
    GLint location = -1;
    GLenum declared = GL_NONE;
};
using NameCache = std::map<std::string, NameInfo, std::less<>>;

const NameInfo& lookup(GLuint program, const std::map<std::string, GLenum>& types, NameCache& cache, const std::string& name) {
    auto it = cache.find(name);
    if (it != cache.end()) return it->second;
    const GLint location = glGetUniformLocation(program, name.c_str());
    return cache.emplace(name, NameInfo{location, location < 0 ? GL_NONE : declared_type(types, name)}).first->second;
}

// One list matched to the program: a name without a location (absent, or optimised out) is
// skipped, as the format says; a type that differs from the declaration is refused.
Expected<std::vector<BoundUniform>> bind(GLuint program, const std::map<std::string, GLenum>& types, NameCache& cache,
                                         const std::vector<UniformValue>& list, const std::string& place) {
    std::vector<BoundUniform> out;
    for (size_t k = 0; k < list.size(); ++k) {
        const UniformValue& u = list[k];
        const auto [location, declared] = lookup(program, types, cache, u.name);
        if (location < 0) continue;
        if (declared != gl_type(u.type))
            return Error{"scene.gl.json: " + place + "[" + std::to_string(k) + "]: " + quote_input(u.name) + " is " +
                         (declared == GL_NONE ? std::string("of no type found") : glsl_type_name(declared)) +
                         " in the program but " + type_name(u.type) + " in scene.gl.json"};
        out.push_back({location, u});
    }
    return out;
}

// The value a uniform has in the program as linked (zero, or the shader's initialiser).
BoundUniform linked_value(GLuint program, const BoundUniform& b) {
    BoundUniform r = b;
    if (b.value.type == UniformType::int_) glGetUniformiv(program, b.location, &r.value.i);
    else glGetUniformfv(program, b.location, r.value.f.data());
    return r;
}

void set_uniform(const BoundUniform& b) {
    const float* v = b.value.f.data();
    switch (b.value.type) {
        case UniformType::int_: glUniform1i(b.location, b.value.i); break;
        case UniformType::float_: glUniform1f(b.location, v[0]); break;
        case UniformType::vec2: glUniform2fv(b.location, 1, v); break;
        case UniformType::vec3: glUniform3fv(b.location, 1, v); break;
        case UniformType::vec4: glUniform4fv(b.location, 1, v); break;
        case UniformType::mat3: glUniformMatrix3fv(b.location, 1, GL_FALSE, v); break;  // column-major, as the format
        case UniformType::mat4: glUniformMatrix4fv(b.location, 1, GL_FALSE, v); break;
    }
}

void set_all(const std::vector<BoundUniform>& list) {
    for (const BoundUniform& b : list) set_uniform(b);
}

Expected<bool> bind_all(const GlFolder& f, GlJobObjects& o) {
    const std::map<std::string, GLenum> types = active_uniforms(o.program);
    NameCache cache;
    std::map<GLint, BoundUniform> initial;  // by location: what a draw's uniforms return to
    auto bound = [&](const std::vector<UniformValue>& list, const std::string& place,
                     std::vector<BoundUniform>& out) -> Expected<bool> {
        auto b = bind(o.program, types, cache, list, place);
        if (!b) return b.error();
        out = std::move(*b);
        for (const BoundUniform& u : out)
            if (!initial.count(u.location)) initial.emplace(u.location, linked_value(o.program, u));
        return true;
    };
    if (auto ok = bound(f.uniforms, "uniforms", o.global); !ok) return ok;
    o.passes.resize(f.passes.size());
    for (size_t k = 0; k < f.passes.size(); ++k)
        if (auto ok = bound(f.passes[k].uniforms, "passes[" + std::to_string(k) + "].uniforms", o.passes[k]); !ok) return ok;
    o.draws.resize(f.draws.size());
    for (size_t k = 0; k < f.draws.size(); ++k)
        if (auto ok = bound(f.draws[k].uniforms, "draws[" + std::to_string(k) + "].uniforms", o.draws[k]); !ok) return ok;
    for (const auto& [location, value] : initial) o.initial.push_back(value);
    // A pass never names a draw's uniform, so after a draw its uniforms return to the global
    // value, or, where no global names them, to the value as linked.
    std::map<GLint, BoundUniform> base = initial;
    for (const BoundUniform& u : o.global) base[u.location] = u;
    o.draws_restore.resize(f.draws.size());
    for (size_t k = 0; k < f.draws.size(); ++k)
        for (const BoundUniform& u : o.draws[k]) o.draws_restore[k].push_back(base.at(u.location));
    return gl_ok("reading the program's uniforms");
}

Expected<bool> upload(const GlFolder& f, GlJobObjects& o) {
    glGenVertexArrays(1, &o.vao);
    glBindVertexArray(o.vao);
    glGenBuffers(1, &o.vbo);
    glBindBuffer(GL_ARRAY_BUFFER, o.vbo);
    glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(f.geometry.size()), f.geometry.data(), GL_STATIC_DRAW);
    for (size_t k = 0; k < f.attributes.size(); ++k) {
        const Attribute& a = f.attributes[k];
        glVertexAttribPointer(GLuint(k), a.components, GL_FLOAT, GL_FALSE, GLsizei(f.stride_bytes),
                              reinterpret_cast<const void*>(uintptr_t(a.offset_bytes)));
        glEnableVertexAttribArray(GLuint(k));
    }
    return gl_ok("uploading geometry.bin (" + std::to_string(f.geometry.size()) + " bytes)");
}

Expected<bool> make_framebuffer(const GlFolder& f, GlJobObjects& o) {
    GLint max_size = 0, viewport[2] = {0, 0};
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    glGetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
    if (f.width > std::min(max_size, viewport[0]) || f.height > std::min(max_size, viewport[1]))
        return Error{"image " + std::to_string(f.width) + "x" + std::to_string(f.height) + " is larger than the driver's " +
                     std::to_string(std::min(max_size, viewport[0])) + "x" + std::to_string(std::min(max_size, viewport[1]))};
    glGenFramebuffers(1, &o.fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, o.fbo);
    glGenRenderbuffers(1, &o.colour);
    glBindRenderbuffer(GL_RENDERBUFFER, o.colour);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA32F, f.width, f.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, o.colour);
    glGenRenderbuffers(1, &o.depth);
    glBindRenderbuffer(GL_RENDERBUFFER, o.depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, f.width, f.height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, o.depth);
    if (auto ok = gl_ok("making the RGBA32F framebuffer"); !ok) return ok;
    const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) return Error{"the RGBA32F framebuffer is incomplete: status " + hex(status)};
    return true;
}

// The framebuffer state the format fixes: no blending, sRGB or dithering, depth GL_LESS cleared
// to 1, back faces culled with counter-clockwise fronts where the folder asks.
void set_fixed_state(const GlFolder& f) {
    glViewport(0, 0, f.width, f.height);
    glDisable(GL_BLEND);
    glDisable(GL_DITHER);
    glDisable(GL_FRAMEBUFFER_SRGB);
    glDisable(GL_SCISSOR_TEST);
    glDisable(GL_MULTISAMPLE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    if (f.cull_back_faces) {
        glEnable(GL_CULL_FACE);
        glFrontFace(GL_CCW);
        glCullFace(GL_BACK);
    } else {
        glDisable(GL_CULL_FACE);
    }
}

}  // namespace

GlJobObjects::~GlJobObjects() {
    if (program && owns_program) glDeleteProgram(program);
    if (vao) glDeleteVertexArrays(1, &vao);
    if (vbo) glDeleteBuffers(1, &vbo);
    if (fbo) glDeleteFramebuffers(1, &fbo);
    if (colour) glDeleteRenderbuffers(1, &colour);
    if (depth) glDeleteRenderbuffers(1, &depth);
    glGetError();  // what a failed job left queued is not the next job's
}

void forget_program(ProgramCache& cache) {
    if (cache.program) glDeleteProgram(cache.program);
    cache = ProgramCache{};
}

namespace {

// What a program is linked from: both sources and the attribute names in binding order, each
// preceded by its length so that no two different inputs give one key.
std::string program_key(const GlFolder& f) {
    std::string key;
    auto add = [&](const std::string& s) { key += std::to_string(s.size()) + ":" + s; };
    add(f.vertex_source);
    add(f.fragment_source);
    for (const Attribute& a : f.attributes) add(a.name);
    return key;
}

// The job's program: the cache's when its key matches (its uniforms put back as linked), else
// a new link, which the cache then keeps in place of its last one.
Expected<bool> job_program(const GlFolder& folder, GlJobObjects& objects, ProgramCache* cache) {
    std::string key;
    if (cache) {
        key = program_key(folder);
        if (cache->key == key) {
            if (cache->failure) return *cache->failure;
            objects.program = cache->program;
            objects.owns_program = false;
            glUseProgram(objects.program);
            for (const auto& [location, value] : cache->linked) set_uniform(value);
            return gl_ok("restoring the kept program's uniforms");
        }
        forget_program(*cache);
    }
    objects.program = glCreateProgram();
    auto linked = link(folder, objects.program);
    if (cache) {
        cache->key = std::move(key);
        if (linked) {
            cache->program = objects.program;
            objects.owns_program = false;
        } else {
            cache->failure = linked.error();
        }
    }
    return linked;
}

}  // namespace

Expected<bool> prepare_job(const GlFolder& folder, GlJobObjects& objects, ProgramCache* cache) {
    gl_ok("");  // errors left from before are not this job's
    if (auto ok = job_program(folder, objects, cache); !ok) return ok;
    if (auto ok = bind_all(folder, objects); !ok) return ok;
    // The values as linked of what this job binds, for the next job that takes the program.
    if (cache && cache->program == objects.program)
        for (const BoundUniform& u : objects.initial) cache->linked.emplace(u.location, u);
    if (auto ok = upload(folder, objects); !ok) return ok;
    return make_framebuffer(folder, objects);
}

Expected<Image> draw_pass(const GlFolder& f, const GlJobObjects& o, size_t pass) {
    set_fixed_state(f);
    glBindFramebuffer(GL_FRAMEBUFFER, o.fbo);
    glClearColor(f.clear_color[0], f.clear_color[1], f.clear_color[2], f.clear_color[3]);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glUseProgram(o.program);
    glBindVertexArray(o.vao);
    // Each pass starts from the program as linked, so that no pass sees what an earlier one set.
    set_all(o.initial);
    set_all(o.global);
    set_all(o.passes[pass]);
    for (size_t k = 0; k < f.draws.size(); ++k) {
        set_all(o.draws[k]);
        glDrawArrays(GL_TRIANGLES, GLint(f.draws[k].first), GLsizei(f.draws[k].count));
        set_all(o.draws_restore[k]);
    }
    if (auto ok = gl_ok("drawing pass " + f.passes[pass].name); !ok) return ok.error();
    const int channels = f.passes[pass].channels;
    Image image = Image::uninitialized(f.width, f.height, channels);
    glPixelStorei(GL_PACK_ALIGNMENT, 4);  // rows of float32: always a multiple of 4 bytes
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, f.width, f.height, channels == 1 ? GL_RED : GL_RGB, GL_FLOAT, image.data());
    if (auto ok = gl_ok("reading pass " + f.passes[pass].name + " back"); !ok) return ok.error();
    // GL's row 0 is the bottom one, the image's the top one.
    const size_t row = size_t(f.width) * size_t(channels);
    for (int y = 0; y < f.height / 2; ++y)
        std::swap_ranges(image.data() + size_t(y) * row, image.data() + size_t(y + 1) * row,
                         image.data() + size_t(f.height - 1 - y) * row);
    return image;
}

}  // namespace phongref::gl_host
