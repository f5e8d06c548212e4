// Reading an input file whole, bounded: scene files, meshes, MTL files, assignments; and opening
// one for a library that reads it itself (images). Anything that is not a regular file (a FIFO,
// /dev/zero, a directory) is refused before a byte is read, and no more than the limit is ever
// read, even from a file that grows while it is read.
// Not for: writing (text_file.h) or decoding images (image/image.h).
#pragma once
#include <cstdint>
#include <string>

#include "base/error.h"

namespace phongref {

// The largest input file phongref reads (docs/cli.md, "Limits"): a 1M-triangle scene with an
// inline mesh in JSON is about 120 MB, so 1 GiB leaves room while bounding memory.
inline constexpr int64_t kMaxInputFileBytes = int64_t(1) << 30;

// An open regular file, closed with the object.
class InputFile {
public:
    InputFile(int fd, int64_t size) : fd_(fd), size_(size) {}
    InputFile(InputFile&& o) noexcept : fd_(o.fd_), size_(o.size_) { o.fd_ = -1; }
    InputFile& operator=(InputFile&&) = delete;
    InputFile(const InputFile&) = delete;
    ~InputFile();
    int fd() const { return fd_; }
    int64_t size() const { return size_; }   // when opened
    int release() { const int fd = fd_; fd_ = -1; return fd; }  // the caller closes it

private:
    int fd_;
    int64_t size_;
};

// Opens path for reading and checks, on the open descriptor (fstat), that it is a regular file
// of at most max_bytes: what is checked is what is read, even if the name changes meanwhile.
// Opened with O_NONBLOCK, because opening a FIFO for reading waits for a writer. Errors:
// "<path>: cannot open: <cause>" (missing, a directory, not a regular file, unreadable) or
// "<path>: larger than the limit of N bytes".
Expected<InputFile> open_regular_file(const std::string& path, int64_t max_bytes = kMaxInputFileBytes);

// The file's bytes, from open_regular_file, with the same errors and "<path>: cannot read: ..."
Expected<std::string> read_regular_file(const std::string& path, int64_t max_bytes = kMaxInputFileBytes);

}  // namespace phongref
