// Writing a render: the multi-layer OpenEXR file (docs/formats.md) and the PNG preview.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "dsr/render.hpp"

namespace dsr {

// OpenEXR's compressions. Pxr24 (floats rounded to 24 bits), B44 (halves in 4x4 blocks) and Dwaa
// (a DCT of halves and floats) lose precision: write_exr refuses them for G-buffer layers.
enum class ExrCompression : uint8_t { None, Rle, Zips, Zip, Piz, Pxr24, B44, Dwaa };
bool is_lossy(ExrCompression compression);

struct ExrOptions {
  bool half_beauty = false;
  ExrCompression compression = ExrCompression::Zip;
  int threads = 0;           // OpenEXR's threads compressing chunks, 0: one per hardware thread (bytes are the same)
  LayerSet layers;           // G-buffer layers to write (those the G-buffer holds)
  std::string scene_file;    // recorded in the header
  std::string settings_json; // recorded in the header
  std::string beauty_note;   // what the beauty holds (header dsr:beauty)
  std::string inputs_hash;   // fingerprint of the scene files and settings (header dsr:inputs)
  std::vector<std::string> ignored_extensions; // extensionsUsed dsr does not implement (dsr:ignoredExtensions)
};

// Written atomically: a temporary file beside `file`, renamed over it when complete.
void write_exr(const std::filesystem::path &file, const RenderOutput &render, const ExrOptions &options);

// Float channels by name (e.g. "mask.edge"), row-major planes of width x height; written atomically.
void write_exr_channels(const std::filesystem::path &file, int width, int height,
                        const std::vector<std::pair<std::string, const float *>> &channels);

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
