#pragma once
// Tools write small JSON documents by hand; this escapes a string for inside the quotes.
#include <string>

namespace serdp {

// Escapes quote, backslash and control characters (\n \r \t, others as \u00XX).
std::string JsonEscape(const std::string& s);

}  // namespace serdp
