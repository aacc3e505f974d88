// Outputs that cannot clobber what a command reads or another output it writes.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace dsr {

// The same file: the same inode when both exist (hard links and symlinks included), else the
// same lexically normal absolute path after resolving what exists of it.
bool same_file(const std::filesystem::path &a, const std::filesystem::path &b);

// Throws dsr::Error when an output (option name, path) is an input (what, path) or another output.
void refuse_clobbering(const std::vector<std::pair<std::string, std::filesystem::path>> &outputs,
                       const std::vector<std::pair<std::string, std::filesystem::path>> &inputs);

} // namespace dsr
