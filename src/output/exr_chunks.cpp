// A chunk's bytes as OpenEXR stores them with no compression, zips or zip, encoded by dsr rather
// than by OpenEXR 3.1's writer, which copies lines slice by slice and deflates with zlib: the
// whole write takes about twice the CPU time (bench/README.md). libdeflate writes the same zlib
// format, faster; OpenEXR 3.2 moved to it for the same reason.
#include <algorithm>
#include <bit>
#include <cstring>
#include <new>
#include <stdexcept>

#include <libdeflate.h>

#include "output/exr_image.hpp"

namespace dsr {

static_assert(std::endian::native == std::endian::little, "OpenEXR stores its values little-endian, as dsr's planes");

namespace {

size_t value_bytes(ExrPixel type) { return type == ExrPixel::Half ? 2 : 4; }

// OpenEXR's zip preprocessing (ImfZip.cpp, Zip::compress): the chunk's even bytes, then its odd
// bytes, each but the first replaced by its difference from the byte before it there, plus 128.
void split_and_difference(const uint8_t *__restrict in, size_t n, uint8_t *__restrict out) {
  const size_t evens = (n + 1) / 2, odds = n / 2;
  if (n == 0) return;
  out[0] = in[0];
  for (size_t k = 1; k < evens; ++k)
    out[k] = uint8_t(in[2 * k] - in[2 * k - 2] + 128);
  if (odds == 0) return;
  out[evens] = uint8_t(in[1] - in[2 * (evens - 1)] + 128);
  for (size_t k = 1; k < odds; ++k)
    out[evens + k] = uint8_t(in[2 * k + 1] - in[2 * k - 1] + 128);
}

libdeflate_compressor *deflater_for(ChunkScratch &scratch, int level) {
  if (scratch.deflater && scratch.deflater_level == level) return scratch.deflater.get();
  scratch.deflater.reset(libdeflate_alloc_compressor(level));
  if (!scratch.deflater) throw std::bad_alloc();
  scratch.deflater_level = level;
  return scratch.deflater.get();
}

// The bytes of one scanline of every channel.
size_t line_bytes(const ExrImage &image) {
  size_t bytes = 0;
  for (const ExrChannel &channel : image.channels)
    bytes += size_t(image.width) * value_bytes(channel.type);
  return bytes;
}

} // namespace

void ChunkScratch::FreeDeflater::operator()(libdeflate_compressor *deflater) const {
  libdeflate_free_compressor(deflater);
}

ChunkScratch::ChunkScratch(size_t bytes) : chunk_bytes(bytes) { size_plane(memory, 3 * bytes); }

size_t max_chunk_bytes(const ExrImage &image, ExrCompression compression) {
  return line_bytes(image) * size_t(std::min(lines_per_chunk(compression), image.height));
}

bool dsr_encodes(ExrCompression compression) {
  return compression == ExrCompression::None || compression == ExrCompression::Zips ||
         compression == ExrCompression::Zip;
}

int lines_per_chunk(ExrCompression compression) { return compression == ExrCompression::Zip ? 16 : 1; }

std::span<const uint8_t> encode_chunk(const ExrImage &image, std::span<const ExrChannel *const> sorted, int y,
                                      const ExrEncoding &encoding, ChunkScratch &scratch) {
  const int lines = std::min(lines_per_chunk(encoding.compression), image.height - y);
  const size_t raw = line_bytes(image) * size_t(lines);
  if (raw > scratch.chunk_bytes) throw std::logic_error("encode_chunk: a chunk larger than its scratch");
  uint8_t *const packed = scratch.memory.data(), *const shuffled = packed + raw, *const compressed = shuffled + raw;
  uint8_t *out = packed;
  for (int line = 0; line < lines; ++line)
    for (const ExrChannel *channel : sorted) {
      const size_t row = size_t(image.width) * value_bytes(channel->type);
      std::memcpy(out, static_cast<const uint8_t *>(channel->data) + size_t(y + line) * row, row);
      out += row;
    }
  if (encoding.compression == ExrCompression::None) return {packed, raw};
  split_and_difference(packed, raw, shuffled);
  // Room for one byte less than the raw lines: libdeflate answers 0 where the stream needs more.
  const size_t size =
      raw < 2 ? 0
              : libdeflate_zlib_compress(deflater_for(scratch, encoding.zip_level), shuffled, raw, compressed, raw - 1);
  // OpenEXR stores a chunk raw where compressing would not make it smaller (and reads it so).
  if (size == 0) return {packed, raw};
  return {compressed, size};
}

} // namespace dsr
