#include "output/output_paths.hpp"

#include "dsr/error.hpp"

namespace dsr {

bool same_file(const std::filesystem::path &a, const std::filesystem::path &b) {
  std::error_code ec;
  if (std::filesystem::exists(a, ec) && std::filesystem::exists(b, ec)) return std::filesystem::equivalent(a, b, ec);
  const std::filesystem::path ca = std::filesystem::weakly_canonical(a, ec);
  const std::filesystem::path cb = std::filesystem::weakly_canonical(b, ec);
  return ca.lexically_normal() == cb.lexically_normal();
}

void refuse_clobbering(const std::vector<std::pair<std::string, std::filesystem::path>> &outputs,
                       const std::vector<std::pair<std::string, std::filesystem::path>> &inputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const auto &[option, path] = outputs[i];
    if (path.empty()) continue;
    for (const auto &[what, input] : inputs)
      if (!input.empty() && same_file(path, input))
        throw Error(path.string(), option + " names " + what + ", which this command reads: refused");
    for (size_t k = 0; k < i; ++k)
      if (!outputs[k].second.empty() && same_file(path, outputs[k].second))
        throw Error(path.string(), option + " and " + outputs[k].first + " name the same file: refused");
  }
}

} // namespace dsr
