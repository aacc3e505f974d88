#include "output/atomic_file.hpp"

#include <fstream>
#include <system_error>
#include <unistd.h>

#include "dsr/error.hpp"

namespace dsr {

void write_atomically(const std::filesystem::path &file,
                      const std::function<void(const std::filesystem::path &)> &write) {
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) throw Error(file.string(), "cannot create the output folder: " + ec.message());
  std::string name = file.stem().string();
  name.insert(name.begin(), '.'); // hidden, so that a directory listing does not show it as an output
  name += ".tmp" + std::to_string(getpid());
  name += file.extension().string();
  const std::filesystem::path tmp = file.parent_path() / name;
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(file.string(), "cannot move the finished file into place: " + ec.message());
  }
}

void write_text_atomically(const std::filesystem::path &file, const std::string &text) {
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    std::ofstream out(tmp);
    out << text << '\n';
    if (!out) throw Error(file.string(), "cannot write");
  });
}

} // namespace dsr
