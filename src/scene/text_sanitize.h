// The one sanitiser for names and other input text that a report shows (JSON, CSV, HTML, text
// files, the terminal): bad UTF-8 replaced, control characters made visible. Not for: quoting
// input inside an error message (escape_input/quote_input in error.h, which this builds on).
#pragma once
#include <string>
#include <string_view>

namespace phongref {

// s with every byte that does not begin a well-formed UTF-8 sequence (RFC 3629, section 4:
// no overlong forms, no surrogates, nothing above U+10FFFF) replaced by U+FFFD, the
// replacement character. A file name is bytes to the system, and a JSON writer must refuse
// or replace them (nlohmann throws type_error 316). Valid text is returned unchanged.
std::string valid_utf8(std::string_view s);

// valid_utf8(s), then every control character (C0, DEL, C1) written as escape_input() writes
// it: \n, \t, \r, \xNN for C0 and DEL, \u00NN for C1. The result is valid UTF-8 with no
// control character, so ESC ] 0 ; ... BEL in a folder name cannot retitle a terminal, a CR
// cannot hide a CSV cell, and a JSON writer cannot throw. Applying it twice changes nothing.
// A backslash is kept as it is: "\x1b" in the output may have been those four characters.
std::string printable_text(std::string_view s);

}  // namespace phongref
