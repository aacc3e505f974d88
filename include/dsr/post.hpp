// Post-processing as deferred renderers apply it after lighting (docs/design.md §11): exposure,
// bloom, tone mapping and post-process anti-aliasing, each stage from its paper, in float (double
// for the log average), the same bytes for any thread count. A chain runs on any linear RGB image:
// dsr's beauty, or a GPU renderer's HDR output.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <glm/glm.hpp>

#include "dsr/camera.hpp"
#include "dsr/display.hpp"
#include "dsr/gbuffer.hpp"
#include "dsr/plane.hpp"

namespace dsr {

// Linear RGB, row-major, row 0 at the top.
struct RgbImage {
  int width = 0, height = 0;
  std::array<Plane<float>, 3> rgb;
  glm::vec3 at(size_t i) const { return {rgb[0][i], rgb[1][i], rgb[2][i]}; }
  void set(size_t i, glm::vec3 c) {
    rgb[0][i] = c.r;
    rgb[1][i] = c.g;
    rgb[2][i] = c.b;
  }
};

// Luminance of linear Rec. 709 / sRGB primaries (ITU-R BT.709-6, item 3.2).
inline constexpr glm::vec3 kRec709Luminance{0.2126f, 0.7152f, 0.0722f};
inline float luminance(glm::vec3 rgb) { return glm::dot(rgb, kRec709Luminance); }

// --- Exposure -----------------------------------------------------------------------------------

enum class ExposureMode : uint8_t {
  Manual, // the image times 2^compensation
  Ev100,  // a camera at EV100 (Lagarde & de Rousiers, "Moving Frostbite to PBR", 2014, eq. 19):
          // times 2^compensation / (1.2 2^ev100)
  Auto,   // times 2^compensation key / (log-average luminance) (Reinhard et al. 2002, eqs. 1-2)
};

struct ExposureStage {
  ExposureMode mode = ExposureMode::Auto;
  float compensation = 0.0f; // stops
  float ev100 = 0.0f;        // Ev100
  float key = 0.18f;         // Auto: Reinhard's key a ("middle grey", 0.18)
  float delta = 1e-4f;       // Auto: Reinhard's delta, which keeps black pixels out of log(0)
  // Auto: pixels whose luminance ranks below the low or above the high percentile are left out of
  // the average (the histogram clipping of engines' auto exposure, here exact ranks, not bins).
  float low_percentile = 0.0f, high_percentile = 100.0f;
};

// exp(mean over the kept pixels of log(delta + L)) (Reinhard et al. 2002, eq. 1), summed in double
// in row order; kept: the pixels whose luminance is a finite number >= 0 and whose rank lies within
// the percentiles (ranks floor(p / 100 (n - 1)) of their sorted luminances, bounds included).
struct LogAverage {
  double luminance = 0.0;
  size_t pixels = 0;  // averaged
  size_t invalid = 0; // left out for a negative or non-finite luminance
};
LogAverage log_average_luminance(const RgbImage &image, float delta, float low_percentile = 0.0f,
                                 float high_percentile = 100.0f);

// The factor the stage multiplies the image by, and for Auto the average it came from.
struct Exposure {
  float scale = 1.0f;
  LogAverage average;
};
Exposure expose(const ExposureStage &stage, const RgbImage &image);

// --- Bloom --------------------------------------------------------------------------------------

enum class BloomMethod : uint8_t {
  Gaussian, // a separable Gaussian of `sigma` pixels at full resolution
  Pyramid,  // Jimenez, "Next Generation Post Processing in Call of Duty: Advanced Warfare", 2014:
            // 13-tap downsamples to `levels` half-resolution levels, 3 x 3 tent upsamples summed
};

struct BloomStage {
  BloomMethod method = BloomMethod::Pyramid;
  float threshold = 1.0f; // the bright pass: max(c - threshold, 0) per channel
  float weight = 0.04f;   // the blurred bright pass added times this
  float sigma = 8.0f;     // Gaussian: pixels
  int levels = 6;         // Pyramid: half-resolution levels below the full one, 1..12
};

// The bright pass of `image`, blurred (the layer post.bloom before it is added).
RgbImage bloom_glow(const BloomStage &stage, const RgbImage &image);

// --- Tone mapping -------------------------------------------------------------------------------

enum class ToneCurve : uint8_t {
  Reinhard,         // L / (1 + L) on luminance (Reinhard et al. 2002, eq. 3)
  ReinhardExtended, // L (1 + L / Lwhite^2) / (1 + L) on luminance (eq. 4)
  PbrNeutral,       // Khronos PBR Neutral (2024), per channel
  AcesNarkowicz,    // Narkowicz's fit of ACES (2016), per channel
  AcesHill,         // Hill's fit of the ACES RRT + sRGB ODT (BakingLab, 2016)
};

struct ToneMapStage {
  ToneCurve curve = ToneCurve::PbrNeutral;
  float white = 0.0f; // ReinhardExtended's Lwhite; 0: the image's largest luminance (the paper's choice)
};

float reinhard(float luminance);
float reinhard_extended(float luminance, float white);
glm::vec3 pbr_neutral(glm::vec3 color);
glm::vec3 aces_narkowicz(glm::vec3 color);
glm::vec3 aces_hill(glm::vec3 color);
// One pixel through the stage's curve; `white` is Lwhite resolved (for ReinhardExtended).
glm::vec3 tone_map(ToneCurve curve, glm::vec3 color, float white);

// --- Anti-aliasing ------------------------------------------------------------------------------

// FXAA 3.11 Quality (Lottes, NVIDIA, 2011), from its published description: luma in alpha is
// sqrt(dot(rgb, (0.299, 0.587, 0.114))) of the linear tonemapped colour (the header's path for
// linear render targets), textures sampled bilinearly with clamped addressing.
struct FxaaStage {
  int preset = 12;                    // 10..15, 20..29 or 39: the edge search's steps
  float subpix = 0.75f;               // sub-pixel aliasing removal, 0..1
  float edge_threshold = 0.166f;      // local contrast needed, 0.063..0.333
  float edge_threshold_min = 0.0833f; // darks left alone below this contrast
};

// The preset's search steps in pixels (FXAA_QUALITY__P0...); empty for an unknown preset.
std::vector<float> fxaa_steps(int preset);

// The image through FXAA; the stage's preset must be known (fxaa_steps not empty).
RgbImage fxaa(const FxaaStage &stage, const RgbImage &image);

// The edge-detect blur of S.T.A.L.K.E.R. (Shishkovtsov, "Deferred Shading in S.T.A.L.K.E.R.", GPU
// Gems 2, 2005, §9.3.3): a pixel is an edge by its G-buffer, not its colour. Of its four diagonal
// neighbours, ne counts the share whose normal is within normal_barrier (cosine) of its own, and of
// its four pairs of opposite neighbours de the share whose depths it lies between smoothly
// (|2 z - za - zb| <= depth_barrier z, view depth z); w = kernel (1 - ne de), and the output is
// the mean of four bilinear samples w texels along the diagonals: 0 away from edges.
struct EdgeBlurStage {
  float normal_barrier = 0.8f;
  float depth_barrier = 0.01f; // relative second difference of view depth
  float kernel = 0.5f;         // texels at a full edge
};

// What the edge-detect blur reads of a render: view depth (+infinity at the sky) and the unit
// shading normal per pixel, row-major.
struct PostGBuffer {
  int width = 0, height = 0;
  std::vector<float> view_depth;
  std::array<std::vector<float>, 3> normal;
};

// A render's: view depth from its depth buffer through the camera's projection, N's normal.
PostGBuffer post_gbuffer(const GBuffer &gbuffer, const Camera &camera);

RgbImage edge_blur(const EdgeBlurStage &stage, const RgbImage &image, const PostGBuffer &gbuffer);

// --- The chain ----------------------------------------------------------------------------------

using PostStage = std::variant<ExposureStage, BloomStage, ToneMapStage, FxaaStage, EdgeBlurStage>;

struct PostChain {
  std::vector<PostStage> stages;                   // applied in order, each kind at most once
  DisplayEncoding display = DisplayEncoding::Srgb; // Srgb or Gamma22
};

// The layer a stage writes: "exposed", "bloom", "tonemapped", "aa", "edgeblur".
std::string post_stage_layer(const PostStage &stage);

// A chain from its JSON ({"display": "srgb", "stages": [{"stage": "exposure", "mode": "auto"},
// ...]}) or its compact form ("exposure:auto,key=0.18;tonemap:reinhard-extended,white=4");
// throws dsr::Error naming the stage and the field.
PostChain parse_post_chain(const std::string &text, const std::string &source);
// The chain as JSON (recorded in the output's header).
std::string post_chain_json(const PostChain &chain);

struct PostResult {
  std::vector<std::pair<std::string, RgbImage>> stages; // each stage's output, by layer name
  std::array<Plane<uint8_t>, 3> display;                // the last output as 8-bit codes (non-finite: 0)
  std::vector<std::pair<std::string, double>> measures; // e.g. exposure.scale, tonemapped.white
};

// Runs `chain` on `image`, with the G-buffer for the edge-detect blur. Throws dsr::Error for a
// non-finite exposure, or an edge blur without a G-buffer.
PostResult apply_post_chain(const PostChain &chain, const RgbImage &image, const PostGBuffer *gbuffer = nullptr);

} // namespace dsr
