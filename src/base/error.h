// A value or one error line, for loaders that must never print or exit (g++ 12 has no
// std::expected). The message is already in the "file: place: cause" form the CLI prints.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace phongref {

struct Error {
    std::string message;
};

// A multi-line message (a library's) as one line: line breaks become "; ", a final one goes.
inline std::string one_line(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    std::string r;
    for (char c : s) {
        if (c == '\n') r += "; ";
        else if (c != '\r') r += c;
    }
    return r;
}

// The longest piece of input a message quotes: names and keys of a few words fit, and a
// 100k-character name cannot turn one error into a page (docs/cli.md, "Limits").
inline constexpr size_t kMaxQuotedBytes = 120;

// Input text made safe to print inside one message line: control characters (C0, DEL and the
// UTF-8 encoded C1 range, which terminals obey as escape sequences) become \n, \t, \xNN, so a
// name holding ESC ] 0 ; ... BEL cannot retitle the terminal, a NUL cannot cut the message
// short and a newline cannot start a second line; after max_bytes the rest is replaced by
// "...(N bytes)". Every message that quotes input goes through this (quote_input() below, and the
// CLI's report_error() on the whole line).
inline std::string escape_input(std::string_view s, size_t max_bytes = std::string::npos) {
    static const char* hex = "0123456789abcdef";
    std::string r;
    size_t n = s.size() < max_bytes ? s.size() : max_bytes;
    while (n > 0 && n < s.size() && (static_cast<unsigned char>(s[n]) & 0xc0) == 0x80) --n;  // whole UTF-8 characters
    for (size_t i = 0; i < n; ++i) {
        const unsigned char c = static_cast<unsigned char>(s[i]);
        if (c == '\n') r += "\\n";
        else if (c == '\t') r += "\\t";
        else if (c == '\r') r += "\\r";
        else if (c < 0x20 || c == 0x7f) r += std::string("\\x") + hex[c >> 4] + hex[c & 15];
        else if (c == 0xc2 && i + 1 < s.size() && static_cast<unsigned char>(s[i + 1]) >= 0x80 &&
                 static_cast<unsigned char>(s[i + 1]) <= 0x9f) {
            const unsigned char d = static_cast<unsigned char>(s[++i]);
            r += std::string("\\u00") + hex[d >> 4] + hex[d & 15];
        } else r += char(c);
    }
    if (n < s.size()) r += "...(" + std::to_string(s.size()) + " bytes)";
    return r;
}
// 'text', escaped and capped: how a message quotes a name, key or value it read.
inline std::string quote_input(std::string_view s) {
    // Appended piecewise: GCC 12 warns (-Wrestrict, falsely) about "'" + std::string.
    std::string r = "'";
    r += escape_input(s, kMaxQuotedBytes);
    r += '\'';
    return r;
}

template <class T>
class Expected {
public:
    Expected(T value) : v_(std::move(value)) {}
    Expected(Error e) : v_(std::move(e)) {}
    explicit operator bool() const { return v_.index() == 0; }
    T& value() & { return std::get<0>(v_); }
    T&& value() && { return std::get<0>(std::move(v_)); }
    const T& value() const& { return std::get<0>(v_); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    T& operator*() { return value(); }
    const T& operator*() const { return value(); }
    const Error& error() const { return std::get<1>(v_); }

private:
    std::variant<T, Error> v_;
};

}  // namespace phongref
