// One scanline OpenEXR image of full-image planes: what write_exr, write_exr_channels and
// write_shadow_maps describe, and the one function that writes it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include <glm/mat4x4.hpp>

#include "dsr/output.hpp"
#include "dsr/plane.hpp"

struct libdeflate_compressor;

namespace dsr {

enum class ExrPixel : uint8_t { Uint, Half, Float }; // OpenEXR's pixel type codes 0, 1, 2

struct ExrChannel {
  std::string name;
  ExrPixel type = ExrPixel::Float;
  const void *data = nullptr; // row-major, width x height values
};

struct ExrAttribute {
  std::string name;
  std::variant<std::string, glm::mat4> value; // OpenEXR's string and m44f
};

struct ExrImage {
  int width = 0, height = 0;
  std::vector<ExrChannel> channels; // in any order: the file stores them sorted by name
  std::vector<ExrAttribute> attributes;
};

struct ExrEncoding {
  ExrCompression compression = ExrCompression::Zip;
  int zip_level = kDefaultZipLevel;
  int threads = 0; // chunks compressed at once, 0: one per hardware thread (the bytes are the same)
};

// Written atomically (a temporary beside `file`, renamed over it). The bytes depend on the image
// and the encoding only, never on the thread count: each chunk is compressed alone.
void write_exr_image(const std::filesystem::path &file, const ExrImage &image, const ExrEncoding &encoding);

// The compressions whose chunks dsr encodes itself (exr_chunks.cpp); OpenEXR encodes the others.
bool dsr_encodes(ExrCompression compression);

// Scanlines in one chunk of a compression dsr encodes: OpenEXR's fixed numbers (ImfCompression.h),
// 16 for zip, 1 for none and zips.
int lines_per_chunk(ExrCompression compression);

// The bytes of the largest chunk of `image` with `compression`, unencoded.
size_t max_chunk_bytes(const ExrImage &image, ExrCompression compression);

// The working memory of one chunk being encoded, for chunks of up to `chunk_bytes`; reused from
// chunk to chunk. One allocation, so that a 1080p zip chunk's buffers take huge pages.
struct ChunkScratch {
  explicit ChunkScratch(size_t chunk_bytes);
  size_t chunk_bytes;
  Plane<uint8_t> memory; // the packed lines, their split and difference, the deflated stream
  struct FreeDeflater {
    void operator()(libdeflate_compressor *deflater) const;
  };
  std::unique_ptr<libdeflate_compressor, FreeDeflater> deflater;
  int deflater_level = 0;
};

// The bytes OpenEXR stores for the chunk of scanlines [y, y + lines_per_chunk) of `image` with
// `encoding` (one of dsr_encodes()): the lines' channels in `sorted` order, little-endian, then for
// zip and zips OpenEXR's byte split and difference, deflated as a zlib stream; the raw lines
// where compressing does not make them smaller. The span points into `scratch`.
std::span<const uint8_t> encode_chunk(const ExrImage &image, std::span<const ExrChannel *const> sorted, int y,
                                      const ExrEncoding &encoding, ChunkScratch &scratch);

} // namespace dsr
