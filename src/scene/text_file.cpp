#include "scene/text_file.h"

#include <unistd.h>

#include <atomic>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <system_error>

namespace phongref {

namespace {

template <class T>
std::string shortest(T v) {
    if (v == 0) return "0";  // also turns -0 into 0
    char buffer[64];
    auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    return std::string(buffer, r.ptr);
}

}  // namespace

std::string format_shortest(double v) { return shortest(v); }
std::string format_shortest(float v) { return shortest(v); }

Expected<bool> write_file_atomically(const std::string& path,
                                     const std::function<bool(const std::string& temp, std::string& cause)>& write_to) {
    namespace fs = std::filesystem;
    static std::atomic<unsigned> counter{0};
    const fs::path target(path);
    // Hidden, in the same folder, with pid and a per-process counter so that two writers of the
    // same name (processes or threads) never share a temporary; the extension is kept.
    const fs::path temp = target.parent_path() / ("." + target.stem().string() + ".tmp-" + std::to_string(getpid()) +
                                                  "-" + std::to_string(counter++) + target.extension().string());
    std::string cause;
    std::error_code ec;
    if (!write_to(temp.string(), cause)) {
        fs::remove(temp, ec);  // best effort; the error reported is the writer's cause
        return Error{path + ": " + cause};
    }
    fs::rename(temp, target, ec);
    if (ec) {
        const std::string message = ec.message();
        fs::remove(temp, ec);
        return Error{path + ": cannot rename temporary file: " + message};
    }
    return true;
}

Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text) {
    return write_file_atomically(path, [&](const std::string& temp, std::string& cause) {
        std::ofstream f(temp, std::ios::binary);
        f << text;
        f.close();
        if (!f) cause = "cannot write";
        return bool(f);
    });
}

}  // namespace phongref
