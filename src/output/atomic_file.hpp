// Atomic output: write to a temporary file beside the target, then rename it over the target,
// so that an interrupted run never leaves a half-written file under the final name.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace dsr {

// Calls write(temporary) and renames the temporary to `file`; removes it if write throws.
// The temporary keeps `file`'s extension, for writers that pick the format from it.
void write_atomically(const std::filesystem::path &file,
                      const std::function<void(const std::filesystem::path &)> &write);

// `text` and a newline, written atomically (JSON reports and stats).
void write_text_atomically(const std::filesystem::path &file, const std::string &text);

} // namespace dsr
