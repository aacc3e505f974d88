#include "limits/json_depth.hpp"

#include "dsr/error.hpp"

namespace dsr {

void check_json_depth(std::string_view text, const std::string &where) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        throw Error(where, "JSON nests more than " + std::to_string(kMaxJsonDepth) + " levels deep (at byte " +
                               std::to_string(i) + "); no glTF, lights, setup or manifest file needs that");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

} // namespace dsr
