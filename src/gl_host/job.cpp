#include "gl_host/job.h"

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <set>
#include <system_error>

#include "base/text_file.h"
#include "gl_host/gl_draw.h"
#include "gl_host/gl_folder.h"
#include "image/image.h"
#include "scene/safe_copy.h"

namespace phongref::gl_host {

namespace fs = std::filesystem;

const char* const kUsage =
    "usage: phongref-gl [--device auto|surfaceless|N] [--passes a,b,...] [--shaders DIR] [--verbose] IN OUT [IN OUT ...]";

namespace {

Expected<DeviceChoice> parse_device(const std::string& s) {
    if (s == "auto") return DeviceChoice{DeviceChoice::Kind::automatic, 0};
    if (s == "surfaceless") return DeviceChoice{DeviceChoice::Kind::surfaceless, 0};
    // An index of at most 3 digits: no machine has a thousand EGL devices.
    if (!s.empty() && s.size() <= 3 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return DeviceChoice{DeviceChoice::Kind::index, std::atoi(s.c_str())};
    return Error{"--device " + quote_input(s) + ": expected auto, surfaceless or a device number (0, 1, ...)"};
}

Expected<std::vector<std::string>> parse_passes(const std::string& s) {
    std::vector<std::string> names;
    size_t start = 0;
    for (;;) {
        const size_t comma = s.find(',', start);
        const std::string name = s.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        if (!is_safe_component(name)) return Error{"--passes: " + unsafe_component_message(name)};
        names.push_back(name);
        if (comma == std::string::npos) return names;
        start = comma + 1;
    }
}

// The passes of the folder to draw, in the folder's order: all, or those --passes names (each
// of which the folder must have).
Expected<std::vector<size_t>> selected_passes(const GlFolder& f, const std::vector<std::string>& wanted) {
    std::vector<size_t> out;
    for (const std::string& name : wanted)
        if (std::none_of(f.passes.begin(), f.passes.end(), [&](const Pass& p) { return p.name == name; })) {
            std::string have;
            for (const Pass& p : f.passes) have += (have.empty() ? "" : ", ") + p.name;
            return Error{"--passes: no pass " + quote_input(name) + " in scene.gl.json (it has " +
                         (have.empty() ? "none" : printable_excerpt(have, 1)) + ")"};
        }
    for (size_t k = 0; k < f.passes.size(); ++k)
        if (wanted.empty() || std::count(wanted.begin(), wanted.end(), f.passes[k].name)) out.push_back(k);
    return out;
}

Expected<bool> ensure_context(Host& host) {
    if (!host.tried) {
        host.tried = true;
        auto gl = open_gl_context(host.device);
        if (gl) host.gl = std::move(*gl);
        else host.gl_error = gl.error().message;
    }
    if (!host.gl) return Error{host.gl_error};
    return true;
}

// Draws and writes the passes under one OutputBatch: renamed together at the end, or removed.
Expected<int> draw_and_write(Host& host, const GlFolder& f, const std::vector<size_t>& passes, const std::string& out) {
    GlJobObjects objects;
    if (auto ok = prepare_job(f, objects, &host.programs); !ok) return ok.error();
    OutputBatch batch;
    for (size_t k : passes) {
        auto image = draw_pass(f, objects, k);
        if (!image) return image.error();
        if (auto ok = write_image(out + "/" + f.passes[k].name + ".exr", *image); !ok) return ok.error();
    }
    if (auto ok = batch.commit(); !ok) return ok.error();
    return int(passes.size());
}

Expected<int> run_job_or_throw(Host& host, const Job& job, const HostOptions& options) {
    auto folder = read_gl_folder(job.in, options.shaders);
    if (!folder) return folder.error();
    auto passes = selected_passes(*folder, options.passes);
    if (!passes) return passes.error();
    if (auto ok = ensure_context(host); !ok) return ok.error();
    std::error_code ec;
    const bool existed = fs::exists(job.out, ec);
    if (!existed) fs::create_directories(job.out, ec);
    if (ec || !fs::is_directory(job.out, ec))
        return Error{job.out + ": cannot make the output folder" + (ec ? ": " + ec.message() : ": not a folder")};
    auto written = draw_and_write(host, *folder, *passes, job.out);
    if (!written && !existed) fs::remove(job.out, ec);  // the folder made for this job, now empty
    return written;
}

}  // namespace

Expected<HostOptions> parse_command_line(const std::vector<std::string>& args) {
    HostOptions o;
    std::vector<std::string> positional;
    for (size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        const bool takes_value = a == "--device" || a == "--passes" || a == "--shaders";
        if (takes_value && i + 1 >= args.size()) return Error{a + " needs a value"};
        if (a == "--device") {
            auto d = parse_device(args[++i]);
            if (!d) return d.error();
            o.device = *d;
        } else if (a == "--passes") {
            auto p = parse_passes(args[++i]);
            if (!p) return p.error();
            o.passes = std::move(*p);
        } else if (a == "--shaders") {
            o.shaders = args[++i];
            if (o.shaders.empty()) return Error{"--shaders needs a folder"};
        } else if (a == "--verbose") {
            o.verbose = true;
        } else if (a == "--help" || a == "-h") {
            o.help = true;
        } else if (a == "--") {
            positional.insert(positional.end(), args.begin() + std::ptrdiff_t(i) + 1, args.end());
            break;
        } else if (!a.empty() && a[0] == '-') {
            return Error{"unknown option " + quote_input(a)};
        } else {
            positional.push_back(a);
        }
    }
    if (o.help) return o;
    if (positional.empty() || positional.size() % 2 != 0)
        return Error{"expected pairs of IN OUT folders, got " + std::to_string(positional.size()) + " names"};
    for (size_t k = 0; k < positional.size(); k += 2) o.jobs.push_back({positional[k], positional[k + 1]});
    return o;
}

Expected<int> run_job(Host& host, const Job& job, const HostOptions& options) {
    try {
        return run_job_or_throw(host, job, options);
    } catch (const std::bad_alloc&) {
        // A folder within the limits can still ask for more than the caller's memory limit allows.
        return Error{"out of memory"};
    } catch (const std::exception& e) {
        return Error{printable_excerpt(e.what(), 1)};
    }
}

}  // namespace phongref::gl_host
