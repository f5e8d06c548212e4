// Numbers as text, in the two forms phongref writes them: the shortest decimal that reads back
// to the same value (scene files, exported SDL, Python and OBJ, messages quoting an input), and
// a printf conversion for figures meant to be read (reports, tables, SVG coordinates).
// Not for: JSON documents (nlohmann::json writes its own numbers) or parsing numbers.
#pragma once
#include <cstdio>
#include <string>

namespace phongref {

// Shortest decimal that reads back to the same value (std::to_chars); zero (also -0) is "0".
// Non-finite values come out as std::to_chars writes them ("inf", "-inf", "nan").
std::string format_shortest(double v);
std::string format_shortest(float v);

// One double through a printf conversion ("%.3g", "%.2f", "%g"); non-finite values as "nan",
// "inf" and "-inf" whatever the conversion, so a report never shows printf's "-nan".
std::string format_figure(double v, const char* conversion);

// A printf format with its arguments into a string of any length: a sentence with figures.
template <class... Args>
std::string format_sentence(const char* format, Args... args) {
    const int n = std::snprintf(nullptr, 0, format, args...);
    if (n <= 0) return {};
    std::string out(size_t(n), '\0');
    std::snprintf(out.data(), out.size() + 1, format, args...);
    return out;
}

}  // namespace phongref
