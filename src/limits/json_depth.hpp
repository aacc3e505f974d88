// JSON nesting checked before a recursive parser sees it: tinygltf's parser recurses once per
// level, so a 40 kB file of nested arrays overflows the stack. glTF needs about ten levels.
#pragma once

#include <string>
#include <string_view>

namespace dsr {

// Levels of [ and { a JSON file (glTF, lights, setup, batch manifest) may nest.
constexpr int kMaxJsonDepth = 256;

// Throws dsr::Error naming `where`, the depth and the byte where it passed kMaxJsonDepth.
// Brackets inside strings do not count; the text need not be valid JSON (the parser says so).
void check_json_depth(std::string_view text, const std::string &where);

} // namespace dsr
