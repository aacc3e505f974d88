// Fuzzes the OpenEXR reading of `dsr compare`: the input is compared with itself over every
// float and half channel it has. A dsr::Error is the expected answer to a bad file.
#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "fuzz_input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  const auto file = dsr::fuzz::write_input(data, size, ".exr");
  try {
    dsr::CompareOptions options;
    options.max_memory = uint64_t(512) << 20;
    const dsr::CompareReport report = dsr::compare_images(file, file, options);
    (void)report.to_json();
  } catch (const dsr::Error &) {
  }
  return 0;
}
