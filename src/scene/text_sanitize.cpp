#include "scene/text_sanitize.h"

#include "base/error.h"

namespace phongref {

namespace {

// The length of the well-formed UTF-8 sequence starting at s[i], or 0 (RFC 3629, section 4,
// the table of well-formed byte sequences).
size_t sequence_length(std::string_view s, size_t i) {
    auto at = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char c = at(i);
    if (c < 0x80) return 1;
    size_t n = 0;
    unsigned char lo = 0x80, hi = 0xbf;  // the allowed range of the second byte
    if (c >= 0xc2 && c <= 0xdf) n = 2;
    else if (c == 0xe0) n = 3, lo = 0xa0;               // no overlong 3-byte forms
    else if (c == 0xed) n = 3, hi = 0x9f;               // no surrogates U+D800..U+DFFF
    else if (c >= 0xe1 && c <= 0xef) n = 3;
    else if (c == 0xf0) n = 4, lo = 0x90;               // no overlong 4-byte forms
    else if (c == 0xf4) n = 4, hi = 0x8f;               // nothing above U+10FFFF
    else if (c >= 0xf1 && c <= 0xf3) n = 4;
    else return 0;                                      // 0x80..0xc1, 0xf5..0xff
    if (i + n > s.size()) return 0;
    if (at(i + 1) < lo || at(i + 1) > hi) return 0;
    for (size_t k = 2; k < n; ++k)
        if (at(i + k) < 0x80 || at(i + k) > 0xbf) return 0;
    return n;
}

}  // namespace

std::string valid_utf8(std::string_view s) {
    std::string r;
    r.reserve(s.size());
    for (size_t i = 0; i < s.size();) {
        const size_t n = sequence_length(s, i);
        if (n == 0) {
            r += "\xef\xbf\xbd";  // U+FFFD
            ++i;
        } else {
            r.append(s.substr(i, n));
            i += n;
        }
    }
    return r;
}

std::string printable_text(std::string_view s) { return escape_input(valid_utf8(s)); }

}  // namespace phongref
