// Every render option in one struct, filled in one place (src/app) and passed by const reference.
// The ground floor of the library: the stages include it, it includes no stage (only the
// G-buffer's layer and format types, and the memory limits).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <glm/glm.hpp>

#include "dsr/gbuffer.hpp"
#include "dsr/limits.hpp"

namespace dsr {

// The camera choices of the command line, resolved against a scene by make_camera().
struct CameraRequest {
  std::optional<std::string> gltf_camera; // index or name
  std::optional<glm::vec3> eye, target;
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float yfov_degrees = 45.0f;
  std::optional<float> znear, zfar;
  bool reversed_z = false;
  // A camera given as matrices (a GPU harness's): world -> view (right-handed, looking along -Z)
  // and view -> Direct3D clip space (z in [0, w]); near, far, the projection type and reversed-Z
  // are read from the projection. Takes precedence over everything above.
  std::optional<glm::mat4> view, projection;
};

// How a depth buffer stores window depth: as float32 (D32_FLOAT), or as unsigned normalized
// integers of 16 or 24 bits (D16_UNORM, D24_UNORM), round(z * (2^n - 1)), to which the depth test
// then applies.
enum class DepthFormat : uint8_t { Float32, Unorm16, Unorm24 };

// Direct3D's rasterizer depth bias (D3D11 functional spec §15.10, D3D12_RASTERIZER_DESC), added to
// each sample's window depth before the depth test: bias = constant * r + slope_scaled *
// MaxDepthSlope, MaxDepthSlope = max(|dz/dx|, |dz/dy|) of the triangle in pixels, r = 1 / (2^n - 1)
// for an n-bit UNORM buffer and 2^(exponent(max z of the triangle) - 23) for float32; |bias| at most
// |clamp| when clamp is not 0 (with clamp's sign). The biased depth is clamped to [0, 1].
struct DepthBias {
  float constant = 0.0f;     // DepthBias (an integer in Direct3D 11; any value here)
  float slope_scaled = 0.0f; // SlopeScaledDepthBias
  float clamp = 0.0f;        // DepthBiasClamp
};

// How shadowed lights are occluded: not at all, by Embree rays (the exact answer), or by shadow
// maps rendered and filtered as a GPU does (ShadowMapSettings).
enum class ShadowMethod : uint8_t { None, RayTraced, ShadowMap };

// How a shadow map is filtered where a receiver looks it up (docs/design.md §6); each tap compares
// the receiver's depth with a texel's, lit when depth <= texel (COMPARISON_LESS_EQUAL).
enum class ShadowFilter : uint8_t {
  Hard,     // one comparison at the nearest texel
  Bilinear, // SampleCmp's 2x2: four comparisons, then bilinear weights
  Pcf,      // the mean of pcf_size x pcf_size comparisons at whole-texel offsets around the nearest texel
  // The Witness's optimized PCF (Castano, "Shadow Mapping Summary", 2013): pcf_size 3, 5 or 7
  // texels wide from 4, 9 or 16 bilinear comparisons with weights / 16, / 144, / 2704
  Optimized,
  // The mean of poisson_taps (16 or 64) bilinear comparisons at the points of kPoissonDisk16 or
  // kPoissonDisk64 (shadow_maps.hpp) times filter_radius texels, the disc turned per pixel when
  // rotate_per_pixel
  Poisson,
  // The moment filters: the map holds moments of depth (MomentSettings), prefiltered, sampled
  // bilinearly and turned into a visibility by a bound on the lit fraction.
  Vsm,   // (z, z^2), Chebyshev's bound (Donnelly & Lauritzen 2006)
  Evsm2, // (e^(c+ z'), its square), z' = 2z - 1, Chebyshev's bound (Lauritzen & McCool 2008)
  Evsm4, // EVSM2's and (-e^(-c- z'), its square): the smaller of the two bounds
  Msm    // (z, z^2, z^3, z^4), the Hamburger 4-moment bound (Peters & Klein 2015)
};

constexpr bool is_moment_filter(ShadowFilter f) { return f >= ShadowFilter::Vsm; }

// How a moment map stores its values: float32 (R32G32[B32A32]_FLOAT) or float16
// (R16G16[B16A16]_FLOAT, every write rounded to the nearest half, ties to even, as the GPU stores it).
enum class MomentFormat : uint8_t { Float32, Float16 };

// The moment filters' maps and lookups (ShadowFilter::Vsm, Evsm2, Evsm4, Msm); defaults follow MJP's
// Shadows sample and the papers behind it (docs/design.md §6).
struct MomentSettings {
  MomentFormat format = MomentFormat::Float32;
  // The separable Gaussian the moment map is prefiltered with: its standard deviation in texels,
  // taps out to ceil(3 sigma); 0: not prefiltered.
  float prefilter_sigma = 1.0f;
  // The variance floor, as a depth deviation (window-depth units): VSM's minimum variance is its
  // square, EVSM's (deviation * c * e^(c z'))^2, the warp's slope carried through (MJP's VSMBias 0.01 x 0.01).
  float min_depth_deviation = 1e-4f;
  // Chebyshev bounds below this are taken as 0 and the rest rescaled: linstep(amount, 1, p), 0..1.
  float light_bleeding_reduction = 0.0f;
  // EVSM's positive and negative exponents; unset: 40 and 5 for float32, 5.54 and 5.54 for float16
  // (the largest whose squared warp the format holds: 42 and 5.54).
  std::optional<glm::vec2> evsm_exponents;
  float msm_moment_bias = 3e-5f; // moments pulled toward (0.5, 0.5, 0.5, 0.5) by this fraction (Peters & Klein)
  float msm_depth_bias = 0.0f;   // subtracted from the receiver's depth before the MSM bound
};

// How a point light's six 90-degree maps are filtered where a lookup's taps cross a face's edge:
// as a cube map, reading the neighbouring face's texels (Direct3D 11's and Vulkan's seamless cube
// filtering), or as six separate spot-light maps, each clamped at its edge (S.T.A.L.K.E.R.'s).
enum class PointShadowLayout : uint8_t { Cube, SixSpots };

// Shadow maps: one perspective map over a spot light's outer cone, six 90-degree maps for a point
// light (its cube faces), orthographic maps fitted to the view for a directional light (one, or
// one per cascade).
struct ShadowMapSettings {
  int size = 2048; // texels per side, 16..16384
  // A directional light's maps: the view's depth range split into this many cascades, 1..8, at
  // lambda log + (1 - lambda) uniform (the practical split of Zhang et al., "Parallel-Split Shadow
  // Maps", 2006), lambda in [0, 1]; the receiver's cascade is the first whose far end is past its
  // view depth.
  int cascades = 1;
  float cascade_lambda = 0.5f;
  PointShadowLayout point_layout = PointShadowLayout::Cube;
  // Each directional map a square around its slice's bounding sphere, its centre snapped to whole
  // texels in the light's frame (Valient, "Stable Rendering of Cascaded Shadow Maps", ShaderX6;
  // MJP's StabilizeCascades): the texels do not crawl as the view moves or turns.
  bool stabilize_cascades = false;
  DepthFormat format = DepthFormat::Float32;
  DepthBias bias{1.0f, 1.5f, 0.0f}; // applied while the maps are rasterized
  // The receiver moved along its geometric normal by this many of the map's texels (at its
  // distance from the light) before the lookup; 0: not moved.
  float normal_offset = 0.0f;
  // Receiver-plane depth bias (Isidoro, "Shadow Mapping: GPU-based Tips and Techniques", GDC 2006;
  // the form of MJP's Shadows sample): each comparison filter's tap compares the depth of the
  // receiver's plane at the tap's offset, less min(|dz/du| + |dz/dv|, 0.01) for the texels of its
  // footprint; the plane is the geometric normal's. Not for the moment filters.
  bool receiver_plane_bias = false;
  ShadowFilter filter = ShadowFilter::Bilinear;
  int pcf_size = 3;              // odd: 3..15 for ShadowFilter::Pcf, 3, 5 or 7 for ShadowFilter::Optimized
  float filter_radius = 1.5f;    // texels, > 0: the Poisson disc's radius
  int poisson_taps = 16;         // 16 or 64: the Poisson disc's points
  bool rotate_per_pixel = false; // Poisson: the disc turned by 2 pi interleaved gradient noise (x, y)
  MomentSettings moments;        // the moment filters'
};

// Which BRDF mixes the metal and dielectric lobes (include/dsr/shading.hpp): the glTF
// specification's, or the simplified mix of engines that share one Fresnel term.
enum class MaterialMix { Specification, Simplified };

// Float: the Highway kernel (src/lighting/shade_kernel.cpp); Double: evaluate_light<double> of
// shading.hpp for every sample and light, the reference the kernel is measured against.
enum class ShadingPrecision : uint8_t { Float, Double };

// Ambient occlusion of the ambient term (docs/design.md §6): none, or Embree rays from each visible
// sample, cosine-distributed over the hemisphere of its normal, reaching `radius` world units.
// Gtao: Intel's XeGTAO over the G-buffer's depth and normals; Hbao: NVIDIA gl_ssao's classic
// horizon-based AO over the depth; Ssao: Crytek's SSAO over the depth (docs/design.md §6).
// Hbao2008: Bavoil and Sainz's 2008 HBAO, its tangent-angle bias, as NVIDIA's DirectX 10 SDK shader.
enum class AoMethod : uint8_t { None, RayTraced, Gtao, Hbao, Ssao, Hbao2008 };

// The methods over the G-buffer: all but none and the rays.
constexpr bool is_screen_space(AoMethod m) { return m != AoMethod::None && m != AoMethod::RayTraced; }
// The methods AoBlur::Bilateral blurs (GTAO has XeGTAO's denoiser instead).
constexpr bool takes_ao_blur(AoMethod m) {
  return m == AoMethod::Ssao || m == AoMethod::Hbao || m == AoMethod::Hbao2008;
}
enum class AoNormal : uint8_t { Shading, Geometric };

// XeGTAO's settings, its defaults (XeGTAO.h, XE_GTAO_DEFAULT_*): slices x steps per slice are its
// quality presets, low 1 x 2, medium 2 x 2, high 3 x 3 (its default), ultra 9 x 3.
struct GtaoSettings {
  int slices = 3, steps = 3;
  float radius_multiplier = 1.457f;        // times AoSettings::radius: the effect radius
  float falloff_range = 0.615f;            // share of the effect radius over which samples fade out
  float sample_distribution_power = 2.0f;  // steps crowd toward the centre
  float final_value_power = 2.2f;          // visibility = pow(visibility, this)
  float depth_mip_sampling_offset = 3.30f; // log2 pixels below which the full-resolution depth is read
  int denoise_passes = 1;                  // XeGTAO_Denoise passes; 0: none (DenoiseBlurBeta 1e4)
};

// gl_ssao's HBAO settings, its defaults (Sample::Tweak); 8 directions x 4 steps are its shader's.
struct HbaoSettings {
  float bias = 0.1f;      // NDotVBias, in [0, 1): elevations below it do not occlude
  float intensity = 1.5f; // PowExponent: ao = pow(ao, this)
};

// HorizonBasedAO.fx's constants (the sample sets them from its UI; these are dsr's defaults).
struct Hbao2008Settings {
  int directions = 16;              // g_NumDir, 1..32 (g_Dirs[32])
  int steps = 8;                    // g_NumSteps, fewer where the radius spans fewer pixels
  float angle_bias_degrees = 30.0f; // g_AngleBias: the horizon starts this far above the tangent
  float attenuation = 1.0f;         // g_Attenuation: falloff 1 - attenuation (r / R)^2
  float contrast = 1.0f;            // g_Contrast before its division by 1 - sin(angle bias)
};

// Crytek's SSAO as Kajalin's ShaderX7 listing has it: cube corners, 8 a ring, in samples / 8 rings.
struct SsaoSettings {
  int samples = 16;           // nSamplesNum: a multiple of 8 (the listing names 8, 16 and 24)
  float offset_scale = 0.01f; // texture coordinates: the rings grow from this x (1 + 2.4 / samples)
};

// A blur of a screen-space method's AO before shading: none, or gl_ssao's cross-bilateral blur
// (hbao_blur.frag.glsl: separable, Gaussian in distance and in view-depth difference, AO and
// depth stored as fp16 between the passes), the depth-aware blur of Ferko's deferred renderer.
enum class AoBlur : uint8_t { None, Bilateral };
struct AoBlurSettings {
  AoBlur method = AoBlur::None;
  int radius = 3;          // KERNEL_RADIUS: taps either side; the Gaussian's sigma is half of it
  float sharpness = 40.0f; // g_Sharpness, per view-space unit: the depth difference's weight
};

// Where a screen-space technique runs: over every pixel, or over the top-left pixel of each 2 x 2
// and upsampled by depth (include/dsr/ambient_occlusion.hpp, upsample_ao).
enum class AoResolution : uint8_t { Full, Half };

struct AoSettings {
  AoMethod method = AoMethod::None;
  float radius = 1.0f; // world units, > 0: the rays' reach, and GTAO's radius before its multiplier
  int samples = 16;    // rays a sample, 1..4096
  AoNormal normal = AoNormal::Shading;
  GtaoSettings gtao;
  HbaoSettings hbao;
  SsaoSettings ssao;
  Hbao2008Settings hbao_2008;
  AoBlurSettings blur;                          // with ssao, hbao or hbao-2008
  AoResolution resolution = AoResolution::Full; // with a screen-space method
  // Jimenez et al. 2016's multi-bounce fit: the ambient term's visibility becomes
  // max(v, ((v a + b) v + c) v) of the diffuse albedo, brighter over bright surfaces.
  bool multibounce = false;
  // With a screen-space method: also trace `samples` rays a pixel and record its error against
  // them (ao_error.* in the stats).
  bool measure_error = false;
};

struct LightingSettings {
  MaterialMix mix = MaterialMix::Specification;
  // Perceptual roughness is clamped to [min_roughness, 1] at shading: 0 is the glTF specification
  // (no floor); kFilamentMinRoughness (0.045) reproduces Filament-style engines.
  float min_roughness = 0.0f;
  ShadingPrecision precision = ShadingPrecision::Float;
  glm::vec3 ambient{0.0f};   // uniform radiance, times occlusion, times the diffuse albedo
  bool tiled_culling = true; // false: every light shades every pixel
  int tile = 16;             // culling tile, pixels per side
  // A light without `range` is culled beyond the distance where its illuminance
  // intensity * max(color) / d^2 falls below this (lux). The radiance it drops at a pixel is at
  // most f * threshold * NoL <= f * threshold, f the BRDF value there (albedo / pi for a diffuse
  // surface); with every range finite, culling drops nothing. 0: no cut-off (range-less lights
  // reach everywhere).
  float light_threshold = 1e-4f;
  ShadowMethod shadows = ShadowMethod::RayTraced;
  ShadowMapSettings shadow_map; // for ShadowMethod::ShadowMap
  // With ShadowMethod::ShadowMap: also trace the shadow rays and measure the maps' visibility
  // against them (LightingCounters::shadow_map_error: the first kMaxVisibilityLights lights, at
  // the opaque surfaces); the image is the maps'.
  bool shadow_map_error = false;
  bool shadow_packets = true;    // rtcOccluded16 packets; false: rtcOccluded1 per ray (same image)
  bool split_layers = false;     // also keep the diffuse and specular halves
  bool lights_layer = false;     // also keep the number of lights evaluated per pixel
  bool visibility_layer = false; // also keep each light's visibility (ShadedImage::visibility)
  AoSettings ao;                 // multiplies the ambient term, and is kept as ShadedImage::ao
};

// How lights given beside the scene (a lights or setup file) combine with the scene's own.
enum class LightsMode { Add, Replace };

// How alpha-BLEND fragments are ordered before they are composited (docs/design.md §7):
// Exact: every fragment of a pixel, farthest first, ties in submission order (the reference);
// SortedByObject: objects back to front by the view depth of their bounds' centre, each object's
// fragments in submission order (what a renderer that sorts draws does);
// KLayers: the k nearest fragments of each pixel composited exactly, farther ones dropped (a k-buffer).
enum class TransparencyMode : uint8_t { Exact, SortedByObject, KLayers };

// What transparent surfaces do to shadow rays. Opaque: nothing, only opaque and alpha-MASK
// surfaces cast shadows (what GPU renderers commonly do; glTF says nothing).
// Transmittance: each BLEND surface a shadow ray crosses scales the light by (1 - alpha).
enum class TransparentShadows : uint8_t { Opaque, Transmittance };

struct TransparencySettings {
  TransparencyMode mode = TransparencyMode::Exact;
  int k_layers = 4;
  TransparentShadows shadows = TransparentShadows::Opaque;
  // Memory for the fragment lists of a sample pass; exceeding it is an error, never a dropped fragment.
  uint64_t max_fragment_bytes = uint64_t(4) << 30;
  bool layers_layer = false; // keep the number of fragments composited per pixel (EXR channel `layers`)
};

// How the samples of a pixel are weighted into its value (when spp > 1): Box, over the pixel;
// Gaussian, sigma 0.5 px, radius 1.5 px, less its value at the radius (pbrt-v4's GaussianFilter);
// BlackmanHarris, 4-term, radius 2 px (a width of 4 pixels).
enum class PixelFilter : uint8_t { Box, Gaussian, BlackmanHarris };

struct RenderSettings {
  int width = 1280;
  int height = 720;
  int threads = 0;      // 0: all hardware threads
  LayerSet aovs;        // layers asked for in the EXR (beauty is always written)
  bool half = false;    // beauty as half instead of float
  int raster_tile = 32; // pixels per side of a rasterizer bin tile
  CameraRequest camera;
  LightingSettings lighting;
  LightsMode lights_mode = LightsMode::Add; // for the lights given to render() beside the scene
  TransparencySettings transparency;
  GBufferFormat gbuffer_format;
  int spp = 1; // samples per pixel: 1 (the pixel centre), 2, 4, 8, 16 (Direct3D patterns), 64, 256, 1024
  PixelFilter filter = PixelFilter::Box;
  // Texture filtering's maximum anisotropy (EXT_texture_filter_anisotropic): 1 is isotropic
  // trilinear filtering, up to 16 probes along the footprint's major axis.
  int anisotropy = 1;
  // The image planes and the per-triangle memory of a render (render() estimates
  // them before allocating; fragment lists have their own limit, transparency.max_fragment_bytes).
  uint64_t max_memory = MemoryLimits{}.max_memory;
};

} // namespace dsr
