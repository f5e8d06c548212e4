// phongref: the command-line front end. Thin by design: parse, call the library, report.
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <exception>

#include "cli/commands.h"
#include "scene/load_scene.h"
#include "scene/tessellate.h"

namespace phongref::cli {

// The one place every error line is printed: escaped as a whole (error.h), so whatever input a
// message quotes, it stays one line and cannot drive the terminal.
void report_error(const std::string& message) {
    std::fprintf(stderr, "phongref: %s\n", escape_input(message).c_str());
}

ImportOptions& import_options() {
    static ImportOptions options;
    return options;
}

void add_import_options(CLI::App& app) {
    ImportOptions& o = import_options();
    app.add_flag("--allow-outside", o.allow_outside,
                 "Let a scene read files outside its own folder (absolute paths, '..', symlinks)");
    app.add_flag("--strict", o.strict, "What a scene file holds that phongref cannot (textures, skins, ...) is an error");
    app.add_option("--scene", o.sidecar, "OBJ scenes: the native JSON scene with the camera, lights and the rest "
                                         "(default: <stem>.scene.json beside the OBJ, else documented defaults)");
}

Expected<Scene> load_scene_or_report(const std::string& path) {
    auto imported = import_scene(path, import_options());
    if (!imported) {
        report_error(imported.error().message);
        return imported.error();
    }
    // Before anything tessellates: a small file may ask for more triangles than memory holds.
    if (auto ok = check_scene_size(imported->scene, path); !ok) {
        report_error(ok.error().message);
        return ok.error();
    }
    for (const std::string& w : imported->warnings)
        std::fprintf(stderr, "%s: warning: %s\n", escape_input(path).c_str(), escape_input(w).c_str());
    return std::move(imported->scene);
}

}  // namespace phongref::cli

namespace {

// On the virtual machines phongref is measured on, a 4 KiB page fault costs ~20 us, and a fresh
// process touches every page of its scene and frame buffers once: 1M triangles at 1920x1080 is
// ~200 MB, ~1 s of faults. glibc 2.35+ backs malloc's large areas with transparent huge pages
// when asked at start-up (GLIBC_TUNABLES=glibc.malloc.hugetlb=1; the GNU C Library manual,
// "Memory Allocation Tunables"), which cuts that 512-fold: phongref re-runs itself once with it
// set, unless the variable already says something about it. bench/README.md has the figures.
void use_huge_pages(char** argv) {
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
    const std::string value = tunables && *tunables ? std::string(tunables) + ":glibc.malloc.hugetlb=1" : "glibc.malloc.hugetlb=1";
    setenv("GLIBC_TUNABLES", value.c_str(), 1);
    execv("/proc/self/exe", argv);  // returns only if it failed: then run as we are
}

// A frame allocates its set-up chunks' records and planes (~100-300 KB each, ~3 MB for 20k
// triangles), which glibc's default 128 KiB threshold gives one fresh mmap each: 4 KiB pages,
// ~800 first-touch faults (~15 ms) per frame in a fresh process. Served from the heaps instead,
// with the heaps grown 8 MiB at a time, they land in the huge pages asked for above (mallopt(3);
// bench/README.md, "The whole process (issue 25)", has the figures). Buffers of 2 MiB and more
// still come 2 MiB-aligned from HugePageAllocator (src/base/huge_pages.h).
void tune_malloc() {
    mallopt(M_MMAP_THRESHOLD, 4 << 20);
    mallopt(M_TOP_PAD, 8 << 20);
}

}  // namespace

int main(int argc, char** argv) {
    use_huge_pages(argv);
    tune_malloc();
    using namespace phongref::cli;
    CLI::App app{
        "phongref: the reference renderer for the classic Phong / Blinn-Phong local illumination model.\n"
        "Run with no arguments to render the embedded default scene to phongref-default.png."};
    app.require_subcommand(0, 1);
    // CLI11's message is the error and a second line "Run with --help for more information":
    // every bad command line gets one line, escaped, as every other error does.
    app.failure_message([](const CLI::App*, const CLI::Error& e) {
        return "phongref: " + phongref::escape_input(e.what()) + " (see --help)\n";
    });
    app.fallthrough();  // the scene-reading options may follow the subcommand
    add_import_options(app);
    app.set_version_flag("--version", "phongref 0.1.0");
    Action action;
    add_render_command(app, action);
    add_info_command(app, action);
    add_export_command(app, action);
    add_crossval_command(app, action);
    add_convert_command(app, action);
    add_compare_command(app, action);
    add_grade_command(app, action);
    add_study_command(app, action);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? kOk : kUsage;
    }
    try {
        return action ? action() : render_default_scene();
    } catch (const std::exception& e) {
        report_error(std::string("internal error: ") + e.what());
        return kRuntime;
    }
}
