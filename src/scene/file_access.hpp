// How the glTF loader opens the files a scene names (tinygltf's file-system callbacks): only
// regular files, only inside the scene's folder (or an asset root) after percent-decoding and
// symlinks, never the working directory, each charged to the memory limit before it is read.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace tinygltf {
struct FsCallbacks;
}

namespace dsr {

struct FileAccess {
  std::filesystem::path root; // canonical: the folder URIs must resolve inside
  std::filesystem::path base; // canonical: the glTF file's folder, which URIs are relative to
  bool allow_outside = false; // read files outside `root` too
  uint64_t budget = 0;        // bytes the files may hold in all
  uint64_t bytes_read = 0;
  std::string refused; // why the first refused file was refused, for the error message
};

// Callbacks reading through `access` (which must outlive the load).
tinygltf::FsCallbacks file_callbacks(FileAccess &access);

// True when `file` (canonical) lies inside `root` (canonical).
bool inside(const std::filesystem::path &file, const std::filesystem::path &root);

} // namespace dsr
