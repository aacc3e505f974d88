#include "output/atomic_file.hpp"

#include <array>
#include <atomic>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <system_error>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dsr/error.hpp"

namespace dsr {

namespace {

// The temporaries being written, for the signal handler to remove: fixed slots, so that the
// handler touches no lock and no allocator (unlink() is async-signal-safe).
constexpr size_t kSlots = 64;
struct Slot {
  std::atomic<bool> used{false};
  char path[PATH_MAX];
};
// Constant-initialised: a dynamic initialiser would touch all 64 slots' pages (256 KB) at start-up.
constinit std::array<Slot, kSlots> slots{};

int claim_slot(const std::string &path) {
  if (path.size() >= PATH_MAX) return -1;
  for (size_t i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (slots[i].used.load() || !slots[i].used.compare_exchange_strong(expected, true)) continue;
    std::memcpy(slots[i].path, path.c_str(), path.size() + 1);
    return int(i);
  }
  return -1; // more writes at once than slots: that temporary is not cleaned up on a signal
}

void release_slot(int slot) {
  if (slot >= 0) slots[size_t(slot)].used.store(false);
}

extern "C" void remove_temporaries_and_exit(int signal) {
  for (Slot &s : slots)
    if (s.used.load()) ::unlink(s.path);
  ::_exit(128 + signal);
}

// The process's umask, read once (umask() can only be read by setting it).
mode_t process_umask() {
  static const mode_t mask = [] {
    const mode_t m = ::umask(022);
    ::umask(m);
    return m;
  }();
  return mask;
}

} // namespace

void remove_temporaries_on_signals() {
  (void)process_umask();
  struct sigaction action {};
  action.sa_handler = remove_temporaries_and_exit;
  sigemptyset(&action.sa_mask);
  for (int s : {SIGINT, SIGTERM, SIGHUP})
    ::sigaction(s, &action, nullptr);
}

void write_atomically(const std::filesystem::path &file,
                      const std::function<void(const std::filesystem::path &)> &write) {
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw Error(file.string(), "cannot create the output folder: " + ec.message());
  // A unique temporary beside the target, created here with O_EXCL (mkstemps): no two writers
  // share one, and nothing planted at a guessable name is followed or overwritten. Hidden, with
  // the target's extension for writers that pick the format from it.
  const std::string extension = file.extension().string();
  std::string name = (file.parent_path() / ("." + file.stem().string() + ".tmp.XXXXXX" + extension)).string();
  const int fd = ::mkstemps(name.data(), int(extension.size()));
  if (fd < 0) {
    const int e = errno;
    throw Error(file.string(), "cannot create a temporary file beside it: " + std::string(std::strerror(e)));
  }
  ::fchmod(fd, 0666 & ~process_umask()); // an output's usual permissions, not mkstemp's 0600
  ::close(fd);
  const std::filesystem::path tmp = name;
  const int slot = claim_slot(name);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    release_slot(slot);
    throw;
  }
  std::filesystem::rename(tmp, file, ec);
  const std::string why = ec.message(); // before remove() reuses ec
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
  }
  release_slot(slot);
  if (ec) throw Error(file.string(), "cannot move the finished file into place: " + why);
}

void write_text_atomically(const std::filesystem::path &file, const std::string &text) {
  write_atomically(file, [&](const std::filesystem::path &tmp) { write_file_bytes(tmp, text + "\n", file); });
}

FileWriter::FileWriter(const std::filesystem::path &path, const std::filesystem::path &named) : named_(named) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC | O_NOFOLLOW);
  if (fd_ < 0) fail(errno);
}

FileWriter::~FileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

int FileWriter::write_at(const void *data, size_t size, uint64_t offset) noexcept {
  const char *bytes = static_cast<const char *>(data);
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pwrite(fd_, bytes + done, size - done, off_t(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    done += size_t(n);
  }
  return 0;
}

void FileWriter::close() {
  // A full disk may only say so when the data reach it.
  const int synced = ::fsync(fd_) != 0 && errno != EINVAL ? errno : 0;
  const int closed = ::close(fd_) != 0 ? errno : 0;
  fd_ = -1;
  if (synced || closed) fail(synced ? synced : closed);
}

void FileWriter::fail(int error) const {
  throw Error(named_.string(), "cannot write: " + std::string(std::strerror(error)));
}

void write_file_bytes(const std::filesystem::path &path, std::string_view bytes, const std::filesystem::path &named) {
  FileWriter out(path, named);
  if (const int error = out.write_at(bytes.data(), bytes.size(), 0)) out.fail(error);
  out.close();
}

} // namespace dsr
