#include "scene/text_file.h"

#include <unistd.h>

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

Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text) {
    namespace fs = std::filesystem;
    const fs::path target(path);
    // A per-process temporary name in the same folder, so the rename stays on one file system.
    fs::path temp = target;
    temp += ".tmp" + std::to_string(getpid());
    {
        std::ofstream f(temp, std::ios::binary);
        f << text;
        f.close();
        if (!f) {
            std::error_code ec;
            fs::remove(temp, ec);
            return Error{target.string() + ": cannot write"};
        }
    }
    std::error_code ec;
    fs::rename(temp, target, ec);
    if (ec) {
        fs::remove(temp, ec);
        return Error{target.string() + ": cannot write: " + ec.message()};
    }
    return true;
}

}  // namespace phongref
