// Reading an input file whole, bounded: scene files, meshes, MTL files, assignments. Anything
// that is not a regular file (a FIFO, /dev/zero, a directory) is refused before it is opened,
// and no more than the limit is ever read, even from a file that grows while it is read.
// Not for: writing (text_file.h) or images (image/image.h).
#pragma once
#include <cstdint>
#include <string>

#include "scene/error.h"

namespace phongref {

// The largest input file phongref reads (docs/cli.md, "Limits"): a 1M-triangle scene with an
// inline mesh in JSON is about 120 MB, so 1 GiB leaves room while bounding memory.
inline constexpr int64_t kMaxInputFileBytes = int64_t(1) << 30;

// The file's bytes. Errors: "<path>: cannot open: <cause>" (missing, not a regular file,
// unreadable) or "<path>: larger than the limit of N bytes".
Expected<std::string> read_regular_file(const std::string& path, int64_t max_bytes = kMaxInputFileBytes);

}  // namespace phongref
