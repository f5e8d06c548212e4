#include "base/read_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace phongref {

InputFile::~InputFile() {
    if (fd_ >= 0) ::close(fd_);
}

Expected<InputFile> open_regular_file(const std::string& path, int64_t max_bytes) {
    // First by name, so that a device is not even opened (opening one can have effects: a tape
    // rewinds, a terminal becomes the controlling one); then on the descriptor, which is what
    // is read.
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
        return Error{path + (S_ISDIR(st.st_mode) ? ": cannot open: is a directory" : ": cannot open: not a regular file")};
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        const int e = errno;
        if (e == ENOENT || e == ENOTDIR) return Error{path + ": cannot open: file does not exist"};
        if (e == EACCES || e == EPERM) return Error{path + ": cannot open: file is not readable"};
        return Error{path + ": cannot open: " + std::strerror(e)};
    }
    InputFile file(fd, 0);
    if (::fstat(fd, &st) != 0) return Error{path + ": cannot open: " + std::strerror(errno)};
    if (S_ISDIR(st.st_mode)) return Error{path + ": cannot open: is a directory"};
    if (!S_ISREG(st.st_mode)) return Error{path + ": cannot open: not a regular file"};
    if (int64_t(st.st_size) > max_bytes)
        return Error{path + ": larger than the limit of " + std::to_string(max_bytes) + " bytes"};
    // Blocking reads from here on (O_NONBLOCK only guarded the open; a regular file ignores it).
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    return InputFile(file.release(), int64_t(st.st_size));
}

Expected<std::string> read_regular_file(const std::string& path, int64_t max_bytes) {
    auto file = open_regular_file(path, max_bytes);
    if (!file) return file.error();
    std::string text;
    text.reserve(size_t(file->size()));
    char buffer[1 << 16];
    for (;;) {
        const ssize_t n = ::read(file->fd(), buffer, sizeof buffer);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) return Error{path + ": cannot read: " + std::strerror(errno)};
        if (n == 0) break;
        if (int64_t(text.size()) + n > max_bytes)
            return Error{path + ": larger than the limit of " + std::to_string(max_bytes) + " bytes"};
        text.append(buffer, size_t(n));
    }
    return text;
}

}  // namespace phongref
