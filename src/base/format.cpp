// The number formatters of base/format.h: one place for the round-trip and the printf forms.
// Not for: writing files (text_file.h).
#include "base/format.h"

#include <charconv>
#include <cmath>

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

std::string format_figure(double v, const char* conversion) {
    if (!std::isfinite(v)) return std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf";
    // 48 bytes, as each formatter this one replaced had: a longer figure (a %f of a value beyond
    // 1e44) is cut, never overrun.
    char b[48];
    std::snprintf(b, sizeof b, conversion, v);
    return b;
}

}  // namespace phongref
