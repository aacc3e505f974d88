// The fuzzers' inputs as files: dsr's loaders read paths (external buffers and images resolve
// relative to the file), so each input is written to a per-process file on tmpfs first.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

namespace dsr::fuzz {

inline std::filesystem::path write_input(const uint8_t *data, size_t size, const std::string &extension) {
  static const std::filesystem::path dir = [] {
    const char *shm = "/dev/shm";
    std::filesystem::path d = std::filesystem::exists(shm) ? shm : std::filesystem::temp_directory_path();
    d /= "dsr-fuzz-" + std::to_string(getpid());
    std::filesystem::create_directories(d);
    return d;
  }();
  const std::filesystem::path file = dir / ("input" + extension);
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char *>(data), std::streamsize(size));
  return file;
}

} // namespace dsr::fuzz
