// Writing a render: the multi-layer OpenEXR file (docs/formats.md) and the PNG preview.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "dsr/post.hpp"
#include "dsr/render.hpp"

namespace dsr {

// OpenEXR's compressions. Pxr24 (floats rounded to 24 bits), B44 (halves in 4x4 blocks) and Dwaa
// (a DCT of halves and floats) lose precision: write_exr refuses them for G-buffer layers.
enum class ExrCompression : uint8_t { None, Rle, Zips, Zip, Piz, Pxr24, B44, Dwaa };
bool is_lossy(ExrCompression compression);

// The deflate level of zip and zips (libdeflate's, as OpenEXR 3.2's), 1 (fastest) to 9 (smallest).
// 2 by measurement on 1080p images: level 1 takes up to 1.7x as long (its matcher is slow on an
// empty background's long runs), level 4 -3 to +7 % of the time for 0-3 % fewer bytes
// (bench/README.md).
inline constexpr int kDefaultZipLevel = 2;

struct ExrOptions {
  bool half_beauty = false;
  ExrCompression compression = ExrCompression::Zip;
  int zip_level = kDefaultZipLevel; // with Zip and Zips
  int threads = 0;                  // threads compressing chunks, 0: one per hardware thread (the bytes are the same)
  LayerSet layers;                  // G-buffer layers to write (those the G-buffer holds)
  std::string scene_file;           // recorded in the header
  std::string settings_json;        // recorded in the header
  std::string beauty_note;          // what the beauty holds (header dsr:beauty)
  std::string inputs_hash;          // fingerprint of the scene files and settings (header dsr:inputs)
  std::vector<std::string> ignored_extensions; // extensionsUsed dsr does not implement (dsr:ignoredExtensions)
  // More float channels of the image's size (the post chain's layers), and the chain (dsr:post).
  std::vector<std::pair<std::string, const float *>> extra_channels;
  std::string post_chain;
};

// Written atomically: a temporary file beside `file`, renamed over it when complete.
void write_exr(const std::filesystem::path &file, const RenderOutput &render, const ExrOptions &options);

// Float channels by name (e.g. "mask.edge"), row-major planes of width x height, and string
// attributes of the header; written atomically.
void write_exr_channels(const std::filesystem::path &file, int width, int height,
                        const std::vector<std::pair<std::string, const float *>> &channels,
                        const std::vector<std::pair<std::string, std::string>> &attributes = {});

// A post chain's result as channels: post.<layer>.R, G, B for each stage's output and
// post.display.R, G, B, the 8-bit display codes / 255 (held in `display_values`).
std::vector<std::pair<std::string, const float *>> post_channels(const PostResult &post, int width, int height,
                                                                 std::array<Plane<float>, 3> &display_values);

// An 8-bit RGB PNG of display codes (row-major planes); written atomically.
void write_display_png(const std::filesystem::path &file, int width, int height,
                       const std::array<Plane<uint8_t>, 3> &codes);

// Each shadow map of `maps` as an EXR in `dir` (created if needed): `light<l>.exr`, or
// `light<l>_<face>.exr` with face +x, -x, +y, -y, +z, -z for a point light; channel Z the stored
// depth (as a float), the light camera in worldToCamera, worldToNDC (Direct3D clip space, as
// write_exr) and dsr:projection, and the light, face and map settings in dsr:shadowMap (JSON).
// Returns the files written, each atomically.
std::vector<std::filesystem::path> write_shadow_maps(const std::filesystem::path &dir, const ShadowMaps &maps,
                                                     const std::vector<Light> &lights);

// sRGB-encoded 8-bit preview of the beauty, clamped to [0, 1]; written atomically.
void write_png_preview(const std::filesystem::path &file, const ShadedImage &beauty);

std::string dsr_version();

} // namespace dsr
