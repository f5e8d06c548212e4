// Writing generated files (images, exported scenes, scripts, reports): atomic replacement of a
// file, and numbers in shortest round-trip form. Not for: reading files, or a format's own
// number syntax.
#pragma once
#include <functional>
#include <string>

#include "scene/error.h"

namespace phongref {

// Lets write_to fill a temporary name in path's folder (same file system, so the rename is
// atomic; unique per process and call), then renames it over path: afterwards the file is
// complete or absent. write_to returns false with a cause on failure. Error: "<path>: <cause>";
// the temporary is removed.
Expected<bool> write_file_atomically(const std::string& path,
                                     const std::function<bool(const std::string& temp, std::string& cause)>& write_to);
// The same for a text: error "<path>: cannot write[: <cause>]".
Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text);

// Shortest decimal that reads back to the same value (std::to_chars); zero (also -0) is "0".
// Non-finite values come out as std::to_chars writes them ("inf", "-inf", "nan").
std::string format_shortest(double v);
std::string format_shortest(float v);

}  // namespace phongref
