// The command-line checks of cli/checks.h: numeric ranges, and outputs that would overwrite an
// input. Not for: file contents (the loaders).
#include "cli/checks.h"

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>

#include "cli/commands.h"
#include "base/format.h"

namespace phongref::cli {

namespace fs = std::filesystem;

CLI::Validator number_in(double lo, double hi) {
    const std::string range = "[" + format_shortest(lo) + ", " + format_shortest(hi) + "]";
    return CLI::Validator(
        [lo, hi, range](std::string& text) -> std::string {
            // strtod, not CLI11's conversion: it reads "nan" and "inf" as numbers, which is what
            // must be refused here, and tells where the number ends.
            const char* begin = text.c_str();
            char* end = nullptr;
            errno = 0;
            const double v = std::strtod(begin, &end);
            const bool whole = !text.empty() && end == begin + text.size();
            if (!whole || !(v >= lo && v <= hi) || !std::isfinite(v))
                return "must be a number in " + range + ", not " + text;
            return "";
        },
        "NUMBER in " + range);
}

namespace {

std::optional<std::pair<dev_t, ino_t>> file_id(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return std::nullopt;  // follows symlinks: a link to an input is the input
    return std::pair{st.st_dev, st.st_ino};
}

}  // namespace

bool outputs_spare_inputs(const std::string& command, const std::vector<NamedFile>& outputs,
                          const std::vector<NamedFile>& inputs) {
    std::map<std::pair<dev_t, ino_t>, const NamedFile*> input_ids;  // each file stat'ed once
    for (const NamedFile& in : inputs)
        if (const auto id = file_id(in.path)) input_ids.emplace(*id, &in);
    for (const NamedFile& out : outputs) {
        const auto out_id = file_id(out.path);
        const auto it = out_id ? input_ids.find(*out_id) : input_ids.end();
        if (it == input_ids.end()) continue;
        const NamedFile& in = *it->second;
        report_error(command + ": " + out.what + " " + out.path + " names " + in.what + " itself (" + in.path +
                     "); refusing to overwrite an input");
        return false;
    }
    return true;
}

std::vector<NamedFile> scene_inputs(const std::string& scene_path, const std::string& what) {
    std::vector<NamedFile> files{{what, scene_path}};
    if (scene_format_of(scene_path) == SceneFormat::obj) {
        const std::string& sidecar = import_options().sidecar;
        files.push_back({what + "'s sidecar",
                         !sidecar.empty() ? sidecar : fs::path(scene_path).replace_extension(".scene.json").string()});
    }
    return files;
}

std::optional<std::pair<size_t, std::string>> path_in_folders(const std::vector<std::string>& paths,
                                                              const std::vector<std::string>& folders) {
    std::map<std::pair<dev_t, ino_t>, const std::string*> ids;
    for (const std::string& f : folders)
        if (const auto id = file_id(f)) ids.emplace(*id, &f);
    if (ids.empty()) return std::nullopt;
    for (size_t i = 0; i < paths.size(); ++i) {
        std::error_code ec;
        // Absolute and without "..", so that the walk up reaches the root ("a/b" has parents "a"
        // and "" only, "/x/y/.." has "/x/y").
        fs::path p = fs::weakly_canonical(fs::absolute(paths[i], ec), ec);
        if (ec) continue;
        for (;;) {
            if (const auto id = file_id(p.string()))
                if (const auto it = ids.find(*id); it != ids.end()) return std::pair{i, *it->second};
            if (!p.has_relative_path()) break;  // the root
            p = p.parent_path();
        }
    }
    return std::nullopt;
}

}  // namespace phongref::cli
