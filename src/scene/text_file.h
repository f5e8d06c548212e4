// Writing generated text files (exported scenes, scripts): atomic replacement of a file, and
// numbers in shortest round-trip form. Not for: reading files, or a format's own number syntax.
#pragma once
#include <string>

#include "scene/error.h"

namespace phongref {

// Writes text to a temporary name in path's folder, then renames it over path: afterwards the
// file is complete or absent. Error: "<path>: cannot write[: <cause>]"; the temporary is removed.
Expected<bool> write_text_file_atomically(const std::string& path, const std::string& text);

// Shortest decimal that reads back to the same value (std::to_chars); zero (also -0) is "0".
// Non-finite values come out as std::to_chars writes them ("inf", "-inf", "nan").
std::string format_shortest(double v);
std::string format_shortest(float v);

}  // namespace phongref
