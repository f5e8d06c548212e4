// Names and folders that come from elsewhere (a shard back from a Slurm node or a CI artifact, a
// student's hand-in): the "one safe component" rule for a name that becomes a path component of a
// run folder, and a copy of a shard's folder that takes only real folders and regular files,
// never following a symbolic link at any depth (openat with O_NOFOLLOW, then fstat).
// Not for: reading one input file (read_file.h) or writing outputs atomically (text_file.h).
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

#include "base/error.h"

namespace phongref {

// One safe component: 1 to 100 bytes of [A-Za-z0-9._-], not starting with '.' (so never "." or
// "..", never hidden, never a separator, the same on every file system); docs/batch.md.
inline constexpr size_t kMaxComponentBytes = 100;
bool is_safe_component(std::string_view name);
// Why NAME is refused, for an error line: "'<name>' is not one safe path component (...)".
std::string unsafe_component_message(std::string_view name);

// SHARD/SUB copied into TO/SUB (WRITE; TO an existing folder) or only checked (TO the target,
// which need not exist yet, or empty): SUB must be a safe component; SHARD/SUB and everything
// under it must be real folders and regular files with one name each (a symbolic link, FIFO,
// socket, device or hard-linked file anywhere is refused, nothing is followed), at most 16
// folders deep; the folders of TO/SUB
// that exist must not be links either. A SUB that SHARD does not hold is nothing to copy. A
// merge checks every shard first, then copies, so a refusal writes nothing. Each file is
// written under a temporary name and renamed, so a file in TO is either the old one or the
// whole new one. Errors: "<path>: <cause>".
Expected<bool> copy_shard_folder(const std::string& shard, const std::string& sub, const std::string& to, bool write);

}  // namespace phongref
