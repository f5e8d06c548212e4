#include "scene/read_file.h"

#include <cstdio>
#include <filesystem>
#include <memory>

namespace phongref {

namespace fs = std::filesystem;

Expected<std::string> read_regular_file(const std::string& path, int64_t max_bytes) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) return Error{path + ": cannot open: file does not exist"};
    if (fs::is_directory(st)) return Error{path + ": cannot open: is a directory"};
    if (!fs::is_regular_file(st)) return Error{path + ": cannot open: not a regular file"};
    const auto size = fs::file_size(path, ec);
    const std::string limit = path + ": larger than the limit of " + std::to_string(max_bytes) + " bytes";
    if (!ec && int64_t(size) > max_bytes) return Error{limit};
    std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    if (!f) return Error{path + ": cannot open: file is not readable"};
    std::string text;
    char buffer[1 << 16];
    for (;;) {
        const size_t n = std::fread(buffer, 1, sizeof buffer, f.get());
        if (n == 0) break;
        if (int64_t(text.size() + n) > max_bytes) return Error{limit};
        text.append(buffer, n);
    }
    if (std::ferror(f.get())) return Error{path + ": cannot read: I/O error"};
    return text;
}

}  // namespace phongref
