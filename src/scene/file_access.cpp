#include "scene/file_access.hpp"

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <tiny_gltf.h>

#include "limits/memory_budget.hpp"

namespace dsr {

bool inside(const std::filesystem::path &file, const std::filesystem::path &root) {
  auto f = file.begin();
  for (auto r = root.begin(); r != root.end(); ++r, ++f)
    if (f == file.end() || *f != *r) return false;
  return true;
}

namespace {

// The URI as the file named it: the path relative to the glTF file's folder.
std::string uri_of(const std::string &path, const FileAccess &a) {
  const std::string base = a.base.string() + "/";
  return path.rfind(base, 0) == 0 ? path.substr(base.size()) : path;
}

void refuse(FileAccess &a, const std::string &why) {
  if (a.refused.empty()) a.refused = why;
}

bool file_exists(const std::string &path, void *user) {
  FileAccess &a = *static_cast<FileAccess *>(user);
  // tinygltf tries the glTF file's folder, then "./" (the working directory): never the latter.
  if (path.rfind("./", 0) == 0) return false;
  const std::string uri = "'" + uri_of(path, a) + "'";
  // An absolute URI reaches here joined to the glTF file's folder: "<folder>//etc/passwd".
  if (!a.allow_outside && path.rfind(a.base.string() + "//", 0) == 0) {
    refuse(a, "the URI " + uri + " is an absolute path: refused (--allow-outside-files reads it)");
    return false;
  }
  std::error_code ec;
  const std::filesystem::path resolved = std::filesystem::canonical(path, ec); // symlinks and ".." resolved
  if (ec) return false;
  if (!a.allow_outside && !inside(resolved, a.root)) {
    refuse(a, "the URI " + uri + " resolves outside the scene's folder " + a.root.string() +
                  ": refused (--allow-outside-files reads it; --asset-root DIR widens the folder)");
    return false;
  }
  struct stat st {};
  if (::stat(resolved.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    refuse(a, "the URI " + uri + " is not a regular file (a directory, FIFO or device is never read)");
    return false;
  }
  return true;
}

// No shell expansion (tinygltf's default may run one). An absolute URI, which tinygltf joins to the
// folder ("<folder>//etc/x"), is its own path where outside files are allowed.
std::string expand_file_path(const std::string &path, void *user) {
  const FileAccess &a = *static_cast<const FileAccess *>(user);
  const std::string joined = a.base.string() + "//";
  return a.allow_outside && path.rfind(joined, 0) == 0 ? path.substr(joined.size() - 1) : path;
}

bool read_whole_file(std::vector<unsigned char> *out, std::string *err, const std::string &path, void *user) {
  FileAccess &a = *static_cast<FileAccess *>(user);
  const std::string uri = "'" + uri_of(path, a) + "'";
  // O_NONBLOCK: a file swapped for a FIFO after file_exists() cannot make open() wait.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    *err = "cannot open: " + std::string(std::strerror(e));
    return false;
  }
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  if (!ok) {
    refuse(a, "the URI " + uri + " is not a regular file (a directory, FIFO or device is never read)");
    *err = "not a regular file";
  } else if (uint64_t(st.st_size) > a.budget - std::min(a.budget, a.bytes_read)) {
    refuse(a, "the URI " + uri + " names a file larger than what the memory limit leaves (" +
                  format_bytes(a.budget - std::min(a.budget, a.bytes_read)) + " of limits.max_memory " +
                  format_bytes(a.budget) + "): not read");
    *err = "over the memory limit";
    ok = false;
  } else {
    out->resize(size_t(st.st_size));
    size_t done = 0;
    while (ok && done < out->size()) {
      const ssize_t n = ::read(fd, out->data() + done, out->size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        const int e = errno;
        *err = n < 0 ? "cannot read: " + std::string(std::strerror(e)) : "the file shrank while it was read";
        ok = false;
      } else {
        done += size_t(n);
      }
    }
    a.bytes_read += done;
  }
  ::close(fd);
  return ok;
}

bool write_whole_file(std::string *err, const std::string &, const std::vector<unsigned char> &, void *) {
  *err = "dsr does not write through the glTF loader";
  return false;
}

} // namespace

tinygltf::FsCallbacks file_callbacks(FileAccess &access) {
  return tinygltf::FsCallbacks{&file_exists, &expand_file_path, &read_whole_file, &write_whole_file, &access};
}

} // namespace dsr
