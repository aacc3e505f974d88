#include "image_io/image_io.hpp"

#include <atomic>
#include <cstdlib>
#include <mutex>

#include <dlfcn.h>

#include "dsr/error.hpp"

namespace dsr {
namespace {

std::atomic<bool> g_loaded{false};

} // namespace

const ImageIoModule &image_io(const std::string &needed_for) {
  static std::once_flag once;
  static const ImageIoModule *module = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    const char *named = std::getenv("DSR_IMAGE_IO_MODULE");
    const char *file = named && *named ? named : kImageIoModuleFile;
    // RTLD_LOCAL: OpenImageIO's hundreds of libraries stay out of the process's global scope.
    void *handle = dlopen(file, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char *why = dlerror();
      failure = why ? why : "dlopen failed";
      return;
    }
    using Entry = const ImageIoModule *(*)();
    const auto entry = reinterpret_cast<Entry>(dlsym(handle, "dsr_image_io_module"));
    const ImageIoModule *found = entry ? entry() : nullptr;
    if (!found || found->abi != kImageIoAbi) {
      failure = std::string(file) + " is not this dsr's image module (rebuild and reinstall dsr)";
      return;
    }
    module = found; // the handle stays open for the life of the process
    g_loaded = true;
  });
  if (!module)
    throw Error(kImageIoModuleFile, "cannot be opened, and " + needed_for + " needs it: " + failure +
                                        " (set DSR_IMAGE_IO_MODULE to its path)");
  return *module;
}

bool image_io_loaded() { return g_loaded; }

} // namespace dsr
