// Text from files (names, URIs, paths) printed to a terminal: control characters escaped, so a
// file cannot move the cursor, clear the screen or forge lines of dsr's output.
#pragma once

#include <string>
#include <string_view>

namespace dsr::app {

// Bytes below 0x20 (newline and tab included) and 0x7f as \xNN; everything else as it is.
inline std::string printable(std::string_view text) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(text.size());
  for (const unsigned char c : text) {
    if (c >= 0x20 && c != 0x7f) {
      out += char(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

} // namespace dsr::app
