// Writing one EXR image. For the compressions dsr encodes, the header and chunk table through
// OpenEXR's core library and the chunks encoded on TBB's threads while earlier ones are written;
// for the others, OpenEXR's C++ writer on its own thread pool.
#include "output/exr_image.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <utility>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <OpenEXR/openexr.h>
#include <tbb/parallel_pipeline.h>

#include "dsr/error.hpp"
#include "output/atomic_file.hpp"
#include "util/thread_arena.hpp"

namespace dsr {

namespace {

// EXR stores channels sorted by name (strcmp's order, which std::string's is).
std::vector<const ExrChannel *> sorted_channels(const ExrImage &image) {
  std::vector<const ExrChannel *> sorted;
  for (const ExrChannel &channel : image.channels)
    sorted.push_back(&channel);
  std::sort(sorted.begin(), sorted.end(), [](const ExrChannel *a, const ExrChannel *b) { return a->name < b->name; });
  for (size_t i = 1; i < sorted.size(); ++i)
    if (sorted[i - 1]->name == sorted[i]->name)
      throw std::logic_error("write_exr_image: two channels named " + sorted[i]->name);
  return sorted;
}

// Names up to this many bytes need no long-name flag in the file's version field (EXR 1.7's limit).
constexpr size_t kShortNameBytes = 31;
// The longest name OpenEXR stores, with the long-name flag (OpenEXR file layout, "Header").
constexpr size_t kMaxNameBytes = 255;

// The core library's output: dsr's temporary, and the first error writing it.
struct CoreOutput {
  FileWriter *file;
  std::string error;
};

int64_t write_to_file(exr_const_context_t, void *user, const void *buffer, uint64_t size, uint64_t offset,
                      exr_stream_error_func_ptr_t) {
  auto *out = static_cast<CoreOutput *>(user);
  if (const int error = out->file->write_at(buffer, size, offset)) {
    if (out->error.empty()) out->error = std::strerror(error);
    return -1;
  }
  return int64_t(size);
}

// The core library's last message on this thread: it reports on the thread of the failing call,
// holding the context's lock (so the handler may not ask the context for its user data).
thread_local std::string core_message;

void keep_message(exr_const_context_t, exr_result_t, const char *message) { core_message = message; }

exr_compression_t core_compression(ExrCompression c) {
  switch (c) {
  case ExrCompression::Zips: return EXR_COMPRESSION_ZIPS;
  case ExrCompression::Zip: return EXR_COMPRESSION_ZIP;
  default: return EXR_COMPRESSION_NONE; // the compressions dsr encodes
  }
}

// A core write context, finished (its chunk table written, its memory freed) however the write ends.
struct CoreContext {
  exr_context_t context = nullptr;
  CoreContext() = default;
  CoreContext(const CoreContext &) = delete;
  CoreContext &operator=(const CoreContext &) = delete;
  exr_result_t finish() {
    exr_context_t open = std::exchange(context, nullptr);
    return open ? exr_finish(&open) : EXR_ERR_SUCCESS;
  }
  ~CoreContext() { finish(); }
};

void write_encoded(const std::filesystem::path &tmp, const std::filesystem::path &file, const ExrImage &image,
                   std::span<const ExrChannel *const> sorted, const ExrEncoding &encoding) {
  FileWriter writer(tmp, file);
  CoreOutput out{&writer, {}};
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.user_data = &out;
  init.write_fn = write_to_file;
  init.error_handler_fn = keep_message;
  const auto check = [&](exr_result_t result) {
    if (result == EXR_ERR_SUCCESS) return;
    const std::string message = std::exchange(core_message, {});
    const std::string why = !out.error.empty() ? out.error
                            : !message.empty() ? message
                                               : exr_get_default_error_message(result);
    throw Error(file.string(), "cannot write EXR: " + why);
  };
  CoreContext core;
  check(exr_start_write(&core.context, tmp.c_str(), EXR_WRITE_FILE_DIRECTLY, &init));
  exr_context_t context = core.context;
  int part = 0;
  check(exr_add_part(context, nullptr, EXR_STORAGE_SCANLINE, &part));
  check(exr_initialize_required_attr_simple(context, part, image.width, image.height,
                                            core_compression(encoding.compression)));
  // The long-name flag only where a name needs it, as OpenEXR's C++ writer sets it.
  const auto long_name = [](const auto &named) { return named.name.size() > kShortNameBytes; };
  if (std::ranges::any_of(image.channels, long_name) || std::ranges::any_of(image.attributes, long_name))
    check(exr_set_longname_support(context, 1));
  for (const ExrChannel *channel : sorted) {
    check(exr_result_t(exr_add_channel(context, part, channel->name.c_str(), exr_pixel_type_t(channel->type),
                                       EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1)));
  }
  for (const ExrAttribute &attribute : image.attributes) {
    if (const auto *text = std::get_if<std::string>(&attribute.value)) {
      check(exr_attr_set_string(context, part, attribute.name.c_str(), text->c_str()));
    } else {
      // GLM (m[column][row], column vectors) and OpenEXR (m[row][column], row vectors) store one
      // transform with one memory layout.
      exr_attr_m44f_t m;
      std::memcpy(m.m, &std::get<glm::mat4>(attribute.value)[0][0], sizeof(m.m));
      check(exr_attr_set_m44f(context, part, attribute.name.c_str(), &m));
    }
  }
  check(exr_write_header(context));

  // Chunks are encoded in parallel, at most `tokens` at once, and written in order. Chunk k uses
  // scratch k % tokens: while chunk k is in flight, k + tokens cannot be (the chunks between them
  // wait behind k to be written, and would make tokens + 1). Two a thread: with threads + 1 a 1080p
  // write took 6-11 % longer (BM_WriteExr, 2 threads).
  const int chunk_lines = lines_per_chunk(encoding.compression);
  const int chunks = (image.height + chunk_lines - 1) / chunk_lines;
  ThreadArena arena(encoding.threads);
  const size_t tokens = size_t(2 * arena.threads());
  const size_t chunk_bytes = max_chunk_bytes(image, encoding.compression);
  std::vector<ChunkScratch> scratch;
  for (size_t t = 0; t < tokens; ++t)
    scratch.emplace_back(chunk_bytes);
  int next = 0;
  struct Encoded {
    int chunk;
    std::span<const uint8_t> bytes;
  };
  arena.execute([&] {
    tbb::parallel_pipeline(
        tokens, tbb::make_filter<void, int>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control &control) {
                  if (next == chunks) control.stop();
                  return next++;
                }) & tbb::make_filter<int, Encoded>(tbb::filter_mode::parallel, [&](int chunk) {
                  return Encoded{chunk, encode_chunk(image, sorted, chunk * chunk_lines, encoding,
                                                     scratch[size_t(chunk) % tokens])};
                }) & tbb::make_filter<Encoded, void>(tbb::filter_mode::serial_in_order, [&](const Encoded &encoded) {
                  check(exr_write_scanline_chunk(context, part, encoded.chunk * chunk_lines, encoded.bytes.data(),
                                                 encoded.bytes.size()));
                }));
  });
  check(core.finish()); // writes the chunk table
  writer.close();
}

Imf::Compression to_imf(ExrCompression c) {
  switch (c) {
  case ExrCompression::None: return Imf::NO_COMPRESSION;
  case ExrCompression::Rle: return Imf::RLE_COMPRESSION;
  case ExrCompression::Zips: return Imf::ZIPS_COMPRESSION;
  case ExrCompression::Zip: return Imf::ZIP_COMPRESSION;
  case ExrCompression::Piz: return Imf::PIZ_COMPRESSION;
  case ExrCompression::Pxr24: return Imf::PXR24_COMPRESSION;
  case ExrCompression::B44: return Imf::B44_COMPRESSION;
  case ExrCompression::Dwaa: return Imf::DWAA_COMPRESSION;
  }
  return Imf::ZIP_COMPRESSION;
}

// OpenEXR compresses the chunks of one file in parallel on its global thread pool; each chunk is
// compressed alone and written in order, so the bytes do not depend on the thread count.
void write_with_openexr(const std::filesystem::path &tmp, const std::filesystem::path &file, const ExrImage &image,
                        const ExrEncoding &encoding) {
  const int threads = thread_count(encoding.threads);
  if (Imf::globalThreadCount() != threads) Imf::setGlobalThreadCount(threads);
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = to_imf(encoding.compression);
    header.zipCompressionLevel() = encoding.zip_level;
    for (const ExrAttribute &attribute : image.attributes) {
      if (const auto *text = std::get_if<std::string>(&attribute.value)) {
        header.insert(attribute.name, Imf::StringAttribute(*text));
      } else {
        Imath::M44f m;
        std::memcpy(&m.x[0][0], &std::get<glm::mat4>(attribute.value)[0][0], sizeof(float) * 16);
        header.insert(attribute.name, Imf::M44fAttribute(m));
      }
    }
    Imf::FrameBuffer fb;
    for (const ExrChannel &channel : image.channels) {
      const auto type = Imf::PixelType(channel.type);
      const size_t bytes = channel.type == ExrPixel::Half ? 2 : 4;
      header.channels().insert(channel.name, Imf::Channel(type));
      fb.insert(channel.name, Imf::Slice(type, const_cast<char *>(static_cast<const char *>(channel.data)), bytes,
                                         bytes * size_t(image.width)));
    }
    Imf::OutputFile out(tmp.c_str(), header);
    out.setFrameBuffer(fb);
    out.writePixels(image.height);
  } catch (const std::exception &e) {
    throw Error(file.string(), std::string("cannot write EXR: ") + e.what());
  }
}

} // namespace

void write_exr_image(const std::filesystem::path &file, const ExrImage &image, const ExrEncoding &encoding) {
  // OpenEXR's C++ writer would cut a longer name short without a word.
  const auto check_name = [&](const std::string &name, const char *what) {
    if (name.empty() || name.size() > kMaxNameBytes)
      throw Error(file.string(), std::string("cannot write EXR: the ") + what + " name '" + name.substr(0, 40) +
                                     (name.size() > 40 ? "...'" : "'") + " has " + std::to_string(name.size()) +
                                     " bytes (OpenEXR stores 1 to 255)");
  };
  for (const ExrChannel &channel : image.channels)
    check_name(channel.name, "channel");
  for (const ExrAttribute &attribute : image.attributes)
    check_name(attribute.name, "attribute");
  const std::vector<const ExrChannel *> sorted = sorted_channels(image);
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    if (dsr_encodes(encoding.compression))
      write_encoded(tmp, file, image, sorted, encoding);
    else
      write_with_openexr(tmp, file, image, encoding);
  });
}

} // namespace dsr
