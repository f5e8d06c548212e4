#include "shader_run/shader_run.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <optional>
#include <system_error>
#include <utility>

#include "crossval/subprocess.h"
#include "scene/text_sanitize.h"

namespace phongref {

namespace fs = std::filesystem;

const char* shader_outcome_name(ShaderOutcome o) {
    switch (o) {
        case ShaderOutcome::rendered: return "rendered";
        case ShaderOutcome::refused: return "refused";
        case ShaderOutcome::nonportable: return "nonportable";
        case ShaderOutcome::compile_error: return "compile-error";
        case ShaderOutcome::timeout: return "timeout";
        case ShaderOutcome::memory: return "memory";
        case ShaderOutcome::crashed: return "crashed";
        case ShaderOutcome::host_error: return "host-error";
    }
    return "host-error";
}

namespace {

// A log as one printable line: its first max_lines non-empty lines, each made printable
// (printable_text, then ASCII) and cut at max_line_bytes, joined by "; ", with how many more there were.
std::string log_excerpt(const std::string& text, int max_lines, size_t max_line_bytes = 200) {
    std::string out, line;
    int lines = 0;
    auto flush = [&] {
        if (line.find_first_not_of(" \t") == std::string::npos) return line.clear();
        if (lines < max_lines) {
            std::string p = printable_text(line.substr(0, std::min(max_line_bytes, line.find_last_not_of(" \t") + 1)));
            for (char& c : p)
                if (static_cast<unsigned char>(c) >= 0x7f) c = '?';  // ASCII only: a terminal, a CSV cell
            out += (out.empty() ? "" : "; ") + p;
        }
        ++lines;
        line.clear();
    };
    for (char c : text) {
        if (c == '\n' || c == '\r') flush();
        else if (line.size() <= max_line_bytes) line += c;
    }
    flush();
    if (lines > max_lines) out += "; ... (" + std::to_string(lines - max_lines) + " more lines)";
    return out;
}

// The text as the preprocessor sees it, line for line: a block comment becomes a blank (keeping
// its line breaks), a line comment nothing, and a backslash-newline joins its lines (GLSL 4.20
// has it; a driver may accept it in 330 too), the line break coming back after the joined line.
std::string preprocessed_view(const std::string& s) {
    std::string t;
    t.reserve(s.size());
    size_t owed = 0;  // line breaks of joined lines, put back at the next one
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '\\' && i + 1 < s.size() && s[i + 1] == '\n') {
            ++i, ++owed;
        } else if (s.compare(i, 2, "/*") == 0) {
            const size_t end = s.find("*/", i + 2);
            t += ' ';
            for (size_t k = i; k < std::min(end, s.size()); ++k)
                if (s[k] == '\n') t += '\n';
            i = end == std::string::npos ? s.size() : end + 1;
        } else if (s.compare(i, 2, "//") == 0) {
            while (i + 1 < s.size() && s[i + 1] != '\n') ++i;
        } else {
            t += s[i];
            if (s[i] == '\n') t.append(owed, '\n'), owed = 0;
        }
    }
    return t;
}

// The directive rule (docs/shader-assignments.md): '#', blanks, then "include" or "extension", as
// the preprocessor would see them (comments and joined lines cannot hide one). The 1-based line
// of the first, or 0.
size_t forbidden_directive(const std::string& source, std::string& which) {
    const std::string s = preprocessed_view(source);
    size_t line = 1;
    for (size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '\n') ++line;
        if (s[i] != '#') continue;
        size_t j = i + 1;
        while (j < s.size() && (s[j] == ' ' || s[j] == '\t')) ++j;
        for (const char* d : {"include", "extension"})
            if (s.compare(j, std::strlen(d), d) == 0) {
                which = d;
                return line;
            }
    }
    return 0;
}

// Every `from` in text replaced by `to`.
std::string replace_all(std::string text, const std::string& from, const std::string& to) {
    for (size_t at = 0; !from.empty() && (at = text.find(from, at)) != std::string::npos; at += to.size())
        text.replace(at, from.size(), to);
    return text;
}

ShaderRun outcome(ShaderOutcome o, std::string message) {
    ShaderRun r;
    r.outcome = o;
    r.message = log_excerpt(message, 1, 4000);
    return r;
}

// phongref-gl is this build's own program. Built with AddressSanitizer (the debug-asan preset) it
// reserves some 16 TB of shadow address space as it starts, which RLIMIT_AS counts, so it could
// not start under any limit: there it runs without one (its CPU time and wall clock are still
// limited), and the test of the `memory` outcome is skipped. Release builds always set it.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

ProcessOptions child_options(const std::string& label, const std::string& work, const std::string& log, int64_t cpu,
                             int64_t as, double wall) {
    ProcessOptions p;
    p.label = label;
    p.working_dir = work;
    p.home = work;
    p.tmpdir = work;
    p.log_path = log;
    p.timeout_seconds = wall;
    p.signal_as_status = true;
    p.limits.cpu_seconds = cpu;
    p.limits.address_space_bytes = as;
    p.limits.no_core_dumps = true;
    p.limits.close_other_fds = true;
    return p;
}

// The words of a failed allocation in a child's log.
bool says_out_of_memory(const std::string& log) {
    return log.find("bad_alloc") != std::string::npos || log.find("ut of memory") != std::string::npos ||
           log.find("Cannot allocate memory") != std::string::npos || log.find("GL_OUT_OF_MEMORY") != std::string::npos;
}

// A child's end that is a limit, not an answer: timeout (the wall clock, or RLIMIT_CPU's SIGXCPU),
// memory (the log says an allocation failed), crashed (any other signal; SIGKILL too, which is
// the hard CPU limit only for a child that ignores SIGXCPU, and otherwise the kernel's OOM killer
// or someone else).
std::optional<ShaderRun> limit_outcome(const Expected<int>& status, const std::string& log, const std::string& what,
                                       const ProcessOptions& p) {
    const int64_t cpu = p.limits.cpu_seconds;
    const double wall = p.timeout_seconds;
    if (!status) {
        if (stopped_by_limit(status.error().message))
            return outcome(ShaderOutcome::timeout, what + ": still running after " + std::to_string(int64_t(wall)) +
                                                       " s of wall-clock time (killed)");
        return outcome(ShaderOutcome::host_error, status.error().message);
    }
    const bool out_of_memory = says_out_of_memory(log);
    const std::string memory = what + ": ran out of its " + std::to_string(p.limits.address_space_bytes >> 20) +
                               " MiB of address space";
    if (*status <= 128) {
        if (*status != 0 && out_of_memory) return outcome(ShaderOutcome::memory, memory + ": " + log_excerpt(log, 1));
        return std::nullopt;
    }
    const int sig = *status - 128;
    if (sig == SIGXCPU)
        return outcome(ShaderOutcome::timeout, what + ": used its " + std::to_string(cpu) + " s of CPU time (killed)");
    const char* abbrev = sigabbrev_np(sig);  // "SEGV"; unlike strsignal, safe in a grader's threads
    const std::string name = "signal " + std::to_string(sig) + (abbrev ? std::string(" (SIG") + abbrev + ")" : "");
    if (out_of_memory) return outcome(ShaderOutcome::memory, memory + " (" + name + ")");
    return outcome(ShaderOutcome::crashed, what + ": killed by " + name);
}

// The student's checked sources as work/in/scene.vert and scene.frag (phongref-gl --shaders),
// so that what the compilers see is the text that was checked, and each scene's exported folder
// as the link work/e/K, so that phongref-gl's lines about it begin "phongref-gl: e/K: ".
std::optional<std::string> stage_work(const fs::path& work, const std::string& vert, const std::string& frag,
                                      const std::vector<ShaderScene>& scenes) {
    std::error_code ec;
    const fs::path in = work / "in", links = work / "e";
    for (const fs::path& p : {in, links, work / "out"})
        if (fs::create_directories(p, ec); ec) return "cannot make " + p.string() + ": " + ec.message();
    for (size_t k = 0; k < scenes.size(); ++k) {
        const fs::path target = fs::absolute(scenes[k].exported_dir, ec);
        if (!ec) fs::create_directory_symlink(target, links / std::to_string(k), ec);
        if (ec) return "cannot link " + scenes[k].exported_dir + " into " + links.string() + ": " + ec.message();
    }
    if (!write_all((in / "scene.vert").string(), vert) || !write_all((in / "scene.frag").string(), frag))
        return "cannot write the shaders into " + in.string() + ": " + std::strerror(errno);
    return std::nullopt;
}

// The EXRs phongref-gl wrote in `from`, moved to out_dir (copied when it is on another file
// system), sorted by file name.
ShaderRun deliver(const fs::path& from, const std::string& out_dir) {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) return outcome(ShaderOutcome::host_error, "cannot make " + out_dir + ": " + ec.message());
    ShaderRun r;
    r.outcome = ShaderOutcome::rendered;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(from, ec))
        if (e.path().extension() == ".exr") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) return outcome(ShaderOutcome::host_error, "phongref-gl wrote no image into " + from.string());
    for (const fs::path& f : files) {
        const fs::path to = fs::path(out_dir) / f.filename();
        fs::rename(f, to, ec);
        if (ec) fs::copy_file(f, to, fs::copy_options::overwrite_existing, ec = {});
        if (ec) return outcome(ShaderOutcome::host_error, "cannot write " + to.string() + ": " + ec.message());
        r.images.push_back(to.string());
    }
    r.message = std::to_string(r.images.size()) + " passes written to " + out_dir;
    return r;
}

// What the reference compiler said of the pair: whether the standard accepts it, and its errors
// quoted with the student's file names; or the limit that stopped it.
struct Validation {
    bool portable = false;
    std::string standard;
    std::optional<ShaderRun> stopped;
};

Validation validate(const std::string& validator, const fs::path& work, const std::string& vertex_path,
                    const std::string& fragment_path, const ShaderRunLimits& lim) {
    const fs::path in = work / "in";
    // The reference compiler links the pair (-l): recursion and a stage interface that does not
    // match are link-time errors of the standard.
    const ProcessOptions vp = child_options("glslangValidator", work.string(), (work / "glslang.log").string(),
                                            lim.validator_cpu_seconds, lim.validator_address_space_bytes,
                                            lim.validator_wall_seconds);
    const auto checked = run_process({validator, "-l", (in / "scene.vert").string(), (in / "scene.frag").string()}, vp);
    const std::string glslang_log = read_all(vp.log_path);
    Validation v;
    if ((v.stopped = limit_outcome(checked, glslang_log, "glslangValidator", vp))) return v;
    v.portable = *checked == 0;
    // glslangValidator prints the file names it read and "ERROR: ..." lines: quote the latter,
    // with the student's own file names in place of the private copies'.
    std::string errors;
    for (size_t at = 0; (at = glslang_log.find("ERROR:", at)) != std::string::npos; ++at)
        errors += glslang_log.substr(at, glslang_log.find('\n', at) - at) + "\n";
    if (errors.empty()) errors = glslang_log;
    errors = replace_all(replace_all(errors, (in / "scene.vert").string(), vertex_path), (in / "scene.frag").string(), fragment_path);
    v.standard = log_excerpt(errors, lim.log_lines);
    return v;
}

// One phongref-gl child's end: per scene it was given, the EXRs it wrote, or the line it wrote
// about the scene (its cause), or nothing (a scene it did not reach); and how the child ended.
struct ChildRun {
    Expected<int> status = 0;
    std::string log;                 // the child's log, the student's file names put back
    // Per scene from `from`: phongref-gl's line about it (its cause), or empty; as written, and
    // with the student's file names in place of scene.vert and scene.frag.
    std::vector<std::string> lines, named_lines;
    ProcessOptions process;
};

// Whether phongref-gl's line says the driver refused the pair (read before the student's file
// names, which could hold any words, are put in).
bool driver_refused(const std::string& raw_line) {
    return raw_line.find("does not compile") != std::string::npos || raw_line.find("does not link") != std::string::npos;
}

ChildRun run_child(const fs::path& work, size_t from, size_t count, const std::string& vertex_path,
                   const std::string& fragment_path, const ShaderRunOptions& options) {
    const ShaderRunLimits& lim = options.limits;
    std::vector<std::string> argv = {options.gl_host};
    if (!options.passes.empty()) {
        std::string list;
        for (const std::string& p : options.passes) list += (list.empty() ? "" : ",") + p;
        argv.insert(argv.end(), {"--passes", list});
    }
    argv.insert(argv.end(), {"--shaders", "in"});
    // Relative to the child's working folder, the private one: short names the log can be read by.
    for (size_t k = from; k < from + count; ++k) argv.insert(argv.end(), {"e/" + std::to_string(k), "out/" + std::to_string(k)});
    ChildRun c;
    c.process = child_options("phongref-gl", work.string(), (work / ("gl-" + std::to_string(from) + ".log")).string(),
                              lim.cpu_seconds, kAddressSanitizer ? 0 : lim.address_space_bytes, lim.wall_seconds);
    // Mesa's on-disk shader cache is the user's (getpwuid's home, not HOME): a student's program
    // is not written there, and no student's drawing is made cheaper by another's.
    // LP_NUM_THREADS=0: llvmpipe rasterises on the child's own thread. The grader already runs
    // one child per core (--threads), and each child's default rasteriser threads (one per core)
    // only added hand-offs between them on a 256 x 256 scene (docs/shader-assignments.md, "Speed").
    c.process.environment = {"MESA_SHADER_CACHE_DISABLE=true", "LP_NUM_THREADS=0"};
    c.status = run_process(argv, c.process);
    const std::string log = read_all(c.process.log_path);
    // The student's file names are put back after the lines are cut: a name may hold a newline.
    const auto named = [&](const std::string& text) {
        return replace_all(replace_all(text, "scene.vert", vertex_path), "scene.frag", fragment_path);
    };
    c.log = named(log);
    c.lines.assign(count, "");
    for (size_t k = from; k < from + count; ++k) {
        const std::string tag = "phongref-gl: e/" + std::to_string(k) + ": ";
        for (size_t at = log.find(tag); at != std::string::npos && c.lines[k - from].empty(); at = log.find(tag, at + 1))
            if (at == 0 || log[at - 1] == '\n')
                c.lines[k - from] = "phongref-gl: " + log.substr(at + tag.size(), log.find('\n', at) - at - tag.size());
    }
    for (const std::string& line : c.lines) c.named_lines.push_back(named(line));
    return c;
}

// A scene the child gave up on with a line of its own: the driver refusing the pair, an
// allocation failing, or the host's own failure.
ShaderRun scene_failure(const std::string& raw_line, const std::string& line, const ShaderRunLimits& lim) {
    if (driver_refused(raw_line))
        return outcome(ShaderOutcome::compile_error, "the driver refuses it: " + log_excerpt(line, 1));
    if (says_out_of_memory(raw_line))
        return outcome(ShaderOutcome::memory, "phongref-gl: ran out of its " + std::to_string(lim.address_space_bytes >> 20) +
                                                  " MiB of address space: " + log_excerpt(line, 1));
    return outcome(ShaderOutcome::host_error, log_excerpt(line, 1));
}

}  // namespace

Expected<std::string> read_student_shader(const std::string& path, int64_t max_bytes) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        const int e = errno;
        if (e == ELOOP) return Error{path + ": a symbolic link (a shader must be a regular file)"};
        return Error{path + ": cannot open: " + std::strerror(e)};
    }
    struct stat st {};
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return Error{path + ": not a regular file"};
    }
    const std::string limit = "the limit of " + std::to_string(max_bytes) + " bytes per shader";
    if (st.st_size > max_bytes) {
        close(fd);
        return Error{path + ": " + std::to_string(int64_t(st.st_size)) + " bytes, above " + limit};
    }
    // Read to one byte past the limit: a file that grows after fstat is still refused.
    std::string text(size_t(max_bytes) + 1, '\0');
    size_t got = 0;
    while (got < text.size()) {
        const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            const int e = errno;
            close(fd);
            return Error{path + ": cannot read: " + std::strerror(e)};
        }
        if (n == 0) break;
        got += size_t(n);
    }
    close(fd);
    if (int64_t(got) > max_bytes) return Error{path + ": grew above " + limit + " while read"};
    text.resize(got);
    // The driver takes the source as a C string: a NUL would cut it short unseen.
    if (const size_t nul = text.find('\0'); nul != std::string::npos)
        return Error{path + ": a NUL byte at byte " + std::to_string(nul)};
    std::string which;
    if (const size_t line = forbidden_directive(text, which))
        return Error{path + ":" + std::to_string(line) + ": #" + which +
                     " is not allowed (a submission is self-contained GLSL 330 core: no #include, no #extension)"};
    return text;
}

namespace {

// Whether phongref-gl finished the job writing into `out`: every pass asked for is there (a job's
// files are renamed into place together at its end; its folder is made at its start), or, with
// no passes named, at least one.
bool job_written(const fs::path& out, const std::vector<std::string>& passes) {
    std::error_code ec;
    if (!passes.empty())
        return std::all_of(passes.begin(), passes.end(), [&](const std::string& p) { return fs::is_regular_file(out / (p + ".exr"), ec); });
    for (const auto& e : fs::directory_iterator(out, ec))
        if (e.path().extension() == ".exr") return true;
    return false;
}

// The scenes from `from` on, drawn by as many children as the limits allow (max_children): each
// child draws the scenes not yet done; one killed on a scene leaves it its outcome.
void draw_scenes(const fs::path& work, const std::vector<ShaderScene>& scenes, const std::string& vertex_path,
                 const std::string& fragment_path, const ShaderRunOptions& options, std::vector<ShaderRun>& runs) {
    size_t from = 0;
    for (int child = 1; from < scenes.size(); ++child) {
        const ChildRun c = run_child(work, from, scenes.size() - from, vertex_path, fragment_path, options);
        const bool killed = !c.status || *c.status > 128;
        size_t k = from;
        for (; k < scenes.size(); ++k) {
            const fs::path out = work / "out" / std::to_string(k);
            if (job_written(out, options.passes)) runs[k] = deliver(out, scenes[k].out_dir);
            else if (!c.lines[k - from].empty()) runs[k] = scene_failure(c.lines[k - from], c.named_lines[k - from], options.limits);
            else break;  // the scene the child did not finish
        }
        if (k == scenes.size()) return;
        if (!killed) {  // an exit that is the host's (a bad command line), not a scene's
            const ShaderRun o = outcome(ShaderOutcome::host_error, "phongref-gl exit " + std::to_string(*c.status) + ": " +
                                                                       (c.log.empty() ? "no message" : log_excerpt(c.log, 1)));
            std::fill(runs.begin() + std::ptrdiff_t(k), runs.end(), o);
            return;
        }
        std::optional<ShaderRun> o = limit_outcome(c.status, c.log, "phongref-gl", c.process);
        runs[k] = o ? *o : outcome(ShaderOutcome::crashed, "phongref-gl: ended early");
        from = k + 1;
        // A timeout has spent the student's CPU budget; a crash or an allocation may be the scene's.
        if (from < scenes.size() && (runs[k].outcome == ShaderOutcome::timeout || child >= options.limits.max_children)) {
            ShaderRun rest = runs[k];
            rest.message = log_excerpt(rest.message + " (on an earlier scene, after which this one was not drawn)", 1, 4000);
            std::fill(runs.begin() + std::ptrdiff_t(from), runs.end(), rest);
            return;
        }
    }
}

}  // namespace

std::vector<ShaderRun> run_student_shaders_on_scenes(const std::vector<ShaderScene>& scenes, const std::string& vertex_path,
                                                     const std::string& fragment_path, const ShaderRunOptions& options) {
    const ShaderRunLimits& lim = options.limits;
    std::vector<ShaderRun> runs(scenes.size());
    auto all = [&](const ShaderRun& r) { return std::vector<ShaderRun>(scenes.size(), r); };
    auto vert = read_student_shader(vertex_path, lim.max_source_bytes);
    if (!vert) return all(outcome(ShaderOutcome::refused, vert.error().message));
    auto frag = read_student_shader(fragment_path, lim.max_source_bytes);
    if (!frag) return all(outcome(ShaderOutcome::refused, frag.error().message));
    if (scenes.empty()) return runs;
    const std::string validator = options.validator.empty() ? find_on_path("glslangValidator") : options.validator;
    if (validator.empty())
        return all(outcome(ShaderOutcome::host_error, "glslangValidator not found on PATH (Debian's glslang-tools)"));
    WorkDir w;
    if (auto ok = open_work_dir(w, "", false, "shader"); !ok) return all(outcome(ShaderOutcome::host_error, ok.error().message));
    const fs::path work(w.path);
    if (auto e = stage_work(work, *vert, *frag, scenes)) return all(outcome(ShaderOutcome::host_error, *e));
    const Validation v = validate(validator, work, vertex_path, fragment_path, lim);
    if (v.stopped) return all(*v.stopped);
    if (!v.portable) {
        // The standard forbids it: compile-error if the driver refuses it too, nonportable if the
        // driver would have drawn it (what a student's own llvmpipe would have shown them). The
        // driver is asked on the first scene: the pair is the same on every scene.
        const ChildRun c = run_child(work, 0, 1, vertex_path, fragment_path, options);
        const bool refused = driver_refused(c.lines[0]);
        return all(outcome(refused ? ShaderOutcome::compile_error : ShaderOutcome::nonportable,
                           (refused ? "does not compile (glslangValidator and the driver): "
                                           : "the driver accepts it but GLSL 330 core does not (glslangValidator): ") +
                               v.standard));
    }
    draw_scenes(work, scenes, vertex_path, fragment_path, options, runs);
    return runs;
}

ShaderRun run_student_shaders(const std::string& exported_dir, const std::string& vertex_path,
                              const std::string& fragment_path, const std::string& out_dir,
                              const ShaderRunOptions& options) {
    return run_student_shaders_on_scenes({{exported_dir, out_dir}}, vertex_path, fragment_path, options)[0];
}

}  // namespace phongref
