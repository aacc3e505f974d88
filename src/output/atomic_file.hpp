// Atomic output: write to a temporary file beside the target, then rename it over the target,
// so that an interrupted run never leaves a half-written file under the final name.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace dsr {

// Calls write(temporary) and renames the temporary to `file`; removes it if write throws. The
// temporary is unique (created with O_EXCL beside `file`, hidden) and keeps `file`'s extension,
// for writers that pick the format from it.
void write_atomically(const std::filesystem::path &file,
                      const std::function<void(const std::filesystem::path &)> &write);

// `text` and a newline, written atomically (JSON reports and stats).
void write_text_atomically(const std::filesystem::path &file, const std::string &text);

// A temporary opened for writing (no symlink followed), every error a full disk can give checked
// (write, fsync, close) and named by `named`, the file the user asked for.
class FileWriter {
public:
  FileWriter(const std::filesystem::path &path, const std::filesystem::path &named);
  FileWriter(const FileWriter &) = delete;
  FileWriter &operator=(const FileWriter &) = delete;
  ~FileWriter();
  // `size` bytes at `offset`; the error (errno) or 0. Throws nothing: C libraries call it.
  int write_at(const void *data, size_t size, uint64_t offset) noexcept;
  void close();                            // syncs and closes; throws Error
  [[noreturn]] void fail(int error) const; // throws Error: "cannot write: " and the error's text

private:
  int fd_ = -1;
  std::filesystem::path named_;
};

// Writes `bytes` to `path` (an existing temporary; no symlink followed), checking every error
// a full disk can give (write, fsync, close); errors name `named`, the file the user asked for.
void write_file_bytes(const std::filesystem::path &path, std::string_view bytes, const std::filesystem::path &named);

// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove the temporaries of the writes in
// progress and exit with 128 + the signal. Call once, before any thread starts.
void remove_temporaries_on_signals();

} // namespace dsr
