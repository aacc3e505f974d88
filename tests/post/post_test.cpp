// Post-processing (include/dsr/post.hpp): the closed forms of exposure and every tone curve, the
// bloom's energy, FXAA against supersampled edges, the chain's parsing, determinism and the
// commands that run it.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include <sys/wait.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <gtest/gtest.h>

#include "dsr/error.hpp"
#include "dsr/post.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

RgbImage filled(int width, int height, glm::vec3 c) {
  RgbImage image;
  image.width = width;
  image.height = height;
  for (size_t k = 0; k < 3; ++k)
    image.rgb[k].assign(size_t(width) * size_t(height), c[int(k)]);
  return image;
}

double sum(const RgbImage &image, size_t channel) {
  double s = 0.0;
  for (float v : image.rgb[channel])
    s += v;
  return s;
}

TEST(Post, TheLogAverageOfAConstantImageIsThatConstant) {
  const RgbImage grey = filled(37, 23, glm::vec3(0.25f));
  const LogAverage a = log_average_luminance(grey, 1e-12f);
  EXPECT_NEAR(a.luminance, 0.25, 1e-6);
  EXPECT_EQ(a.pixels, 37u * 23u);
  // Reinhard's delta is inside the log: exp(log(delta + L)).
  EXPECT_NEAR(log_average_luminance(grey, 0.01f).luminance, 0.26, 1e-6);
  // The geometric mean: half the pixels at 4, half at 1/4, give 1.
  RgbImage two = filled(2, 1, glm::vec3(4.0f));
  two.set(1, glm::vec3(0.25f));
  EXPECT_NEAR(log_average_luminance(two, 1e-12f).luminance, 1.0, 1e-6);
}

TEST(Post, AutoExposureBringsTheLogAverageToTheKey) {
  const RgbImage grey = filled(16, 16, glm::vec3(0.05f));
  ExposureStage s;
  EXPECT_NEAR(expose(s, grey).scale, 0.18 / (0.05 + 1e-4), 1e-4);
  s.compensation = 1.0f; // a stop: twice
  EXPECT_NEAR(expose(s, grey).scale, 2.0 * 0.18 / (0.05 + 1e-4), 1e-4);
  s.mode = ExposureMode::Manual;
  EXPECT_EQ(expose(s, grey).scale, 2.0f);
  s.mode = ExposureMode::Ev100; // Lagarde and de Rousiers: 1 / (1.2 2^EV100)
  s.compensation = 0.0f;
  s.ev100 = 3.0f;
  EXPECT_NEAR(expose(s, grey).scale, 1.0 / (1.2 * 8.0), 1e-7);
}

TEST(Post, PercentileClippingLeavesOutliersOutOfTheAverage) {
  // 2 % of the pixels a thousand times brighter: with the top 5 % left out, the average is the
  // rest's; without, it is pulled up.
  RgbImage image = filled(100, 100, glm::vec3(0.1f));
  for (size_t i = 0; i < 200; ++i)
    image.set(i * 50, glm::vec3(100.0f));
  EXPECT_GT(log_average_luminance(image, 1e-12f).luminance, 0.11);
  const LogAverage clipped = log_average_luminance(image, 1e-12f, 0.0f, 95.0f);
  EXPECT_NEAR(clipped.luminance, 0.1, 1e-6);
  EXPECT_EQ(clipped.pixels, 9800u);
  // Pixels of negative or non-finite luminance are counted, not averaged.
  image.set(1, glm::vec3(-1.0f));
  image.set(2, glm::vec3(NAN));
  EXPECT_EQ(log_average_luminance(image, 1e-12f).invalid, 2u);
}

TEST(Post, ToneCurvesMatchTheirClosedForms) {
  EXPECT_EQ(reinhard(1.0f), 0.5f);
  EXPECT_NEAR(reinhard(3.0f), 0.75f, 1e-7);
  for (float white : {1.0f, 2.0f, 11.2f, 1000.0f})
    EXPECT_NEAR(reinhard_extended(white, white), 1.0f, 1e-6) << white; // Lwhite maps to 1
  EXPECT_NEAR(reinhard_extended(1.0f, 2.0f), 0.625f, 1e-7);            // 1 (1 + 1/4) / 2
  // On luminance: the colour's ratios are kept.
  const glm::vec3 c = tone_map(ToneCurve::Reinhard, {2.0f, 1.0f, 0.5f}, 0.0f);
  EXPECT_NEAR(c.r / c.g, 2.0f, 1e-6);
  EXPECT_NEAR(luminance(c), reinhard(luminance({2.0f, 1.0f, 0.5f})), 1e-6);
  // PBR Neutral: below the compression start only the toe's offset (0.04, or x - 6.25 x^2 for a
  // channel minimum x < 0.08) is taken off; far above, the peak approaches 1 and the colour white.
  EXPECT_NEAR(pbr_neutral(glm::vec3(0.5f)).r, 0.46f, 1e-6);
  EXPECT_NEAR(pbr_neutral(glm::vec3(0.05f)).g, 0.05f - (0.05f - 6.25f * 0.0025f), 1e-7);
  const glm::vec3 red = pbr_neutral({0.6f, 0.3f, 0.2f});
  EXPECT_NEAR(red.r, 0.56f, 1e-6);
  EXPECT_NEAR(red.b, 0.16f, 1e-6);
  const float peak = 10.0f - 0.04f, new_peak = 1.0f - 0.24f * 0.24f / (peak + 0.24f - 0.76f);
  EXPECT_NEAR(pbr_neutral(glm::vec3(10.0f)).r, new_peak, 1e-6);
  const glm::vec3 bright = pbr_neutral({40.0f, 20.0f, 10.0f});
  EXPECT_LT(bright.r, 1.0f);
  EXPECT_GT(bright.b / bright.r, 0.85f); // desaturated toward white (0.25 before)
  // ACES fits: Narkowicz's rational at 1; Hill's clamps 0 and large values to [0, 1].
  EXPECT_NEAR(aces_narkowicz(glm::vec3(1.0f)).r, 2.54f / 3.16f, 1e-6);
  EXPECT_EQ(aces_narkowicz(glm::vec3(100.0f)).g, 1.0f);
  EXPECT_EQ(aces_hill(glm::vec3(0.0f)), glm::vec3(0.0f));
  EXPECT_EQ(aces_hill(glm::vec3(1e4f)), glm::vec3(1.0f));
  float last = 0.0f;
  for (float x = 0.01f; x < 20.0f; x *= 1.3f) { // monotonic
    EXPECT_GE(aces_hill(glm::vec3(x)).g, last) << x;
    last = aces_hill(glm::vec3(x)).g;
  }
}

// A black image with a bright square in its middle.
RgbImage bright_square(int size, int square, float value) {
  RgbImage image = filled(size, size, glm::vec3(0.0f));
  for (int y = (size - square) / 2; y < (size + square) / 2; ++y)
    for (int x = (size - square) / 2; x < (size + square) / 2; ++x)
      image.set(size_t(y * size + x), glm::vec3(value, value * 0.5f, value * 2.0f));
  return image;
}

TEST(Post, BloomsBlurKeepsTheBrightPassesEnergy) {
  const RgbImage image = bright_square(96, 6, 3.0f);
  double bright[3];
  for (size_t c = 0; c < 3; ++c)
    bright[c] = 36.0 * std::max(0.0, (c == 0 ? 3.0 : c == 1 ? 1.5 : 6.0) - 1.0);
  BloomStage s;
  s.method = BloomMethod::Gaussian;
  s.sigma = 4.0f;
  const RgbImage gaussian = bloom_glow(s, image);
  s.method = BloomMethod::Pyramid;
  s.levels = 4;
  const RgbImage pyramid = bloom_glow(s, image);
  // The Gaussian's taps sum to 1: exact away from the borders. The pyramid's stride-2 filters
  // are not exactly mass-preserving where its coarse levels reach the clamped borders: 0.3 % here.
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_NEAR(sum(gaussian, c), bright[c], 1e-5 * bright[c]) << c;
    EXPECT_NEAR(sum(pyramid, c), bright[c], 5e-3 * bright[c]) << c;
  }
  // The blur spreads the glow: the square's centre keeps less than its bright pass.
  EXPECT_LT(gaussian.rgb[0][48 * 96 + 48], 2.0f * 0.5f);
  EXPECT_GT(gaussian.rgb[0][48 * 96 + 60], 0.0f);
  // Nothing over the threshold: no glow.
  const RgbImage dim = bright_square(32, 4, 0.9f);
  const RgbImage none = bloom_glow(s, dim);
  EXPECT_EQ(sum(none, 0) + sum(none, 1), 0.0);
}

// An edge through the image: 1 above the line y = y0 + slope (x - x0) (in pixels, rows down),
// sampled at the pixel centre (spp 1), or the fraction of 8 x 8 samples above it (the spp 64
// reference).
RgbImage edge_image(float slope, float y0, bool supersampled, bool vertical = false) {
  const int size = 48;
  RgbImage image = filled(size, size, glm::vec3(0.0f));
  const int n = supersampled ? 8 : 1;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      int above = 0;
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const float px = float(x) + (float(i) + 0.5f) / float(n), py = float(y) + (float(j) + 0.5f) / float(n);
          const float a = vertical ? px : py, b = vertical ? py : px;
          above += a < y0 + slope * (b - 24.0f);
        }
      image.set(size_t(y * size + x), glm::vec3(float(above) / float(n * n)));
    }
  return image;
}

double rmse(const RgbImage &a, const RgbImage &b) {
  double s = 0.0;
  for (size_t i = 0; i < a.rgb[1].size(); ++i)
    s += (a.rgb[1][i] - b.rgb[1][i]) * (a.rgb[1][i] - b.rgb[1][i]);
  return std::sqrt(s / double(a.rgb[1].size()));
}

TEST(Post, FxaaMovesEdgesTowardTheSupersampledEdgeAndLeavesFlatRegions) {
  struct Edge {
    const char *name;
    float slope, y0;
    bool vertical;
  };
  const float tan30 = std::tan(30.0f * 3.14159265f / 180.0f);
  for (const Edge &e : {Edge{"horizontal", 0.0f, 24.4f, false}, Edge{"vertical", 0.0f, 24.4f, true},
                        Edge{"30 degrees", tan30, 24.3f, false}})
    for (int preset : {10, 12, 15, 20, 29, 39}) {
      const RgbImage aliased = edge_image(e.slope, e.y0, false, e.vertical);
      const RgbImage reference = edge_image(e.slope, e.y0, true, e.vertical);
      FxaaStage s;
      s.preset = preset;
      const RgbImage aa = fxaa(s, aliased);
      EXPECT_LT(rmse(aa, reference), rmse(aliased, reference)) << e.name << " preset " << preset;
      // Pixels two or more pixels from the edge are left exactly as they were.
      size_t changed_far = 0, changed = 0;
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
          const float a = e.vertical ? float(x) + 0.5f : float(y) + 0.5f, b = e.vertical ? float(y) : float(x);
          const float distance = std::abs(a - (e.y0 + e.slope * (b + 0.5f - 24.0f))) * std::cos(std::atan(e.slope));
          const size_t i = size_t(y * 48 + x);
          changed += aa.rgb[1][i] != aliased.rgb[1][i];
          changed_far += distance > 2.0f && aa.rgb[1][i] != aliased.rgb[1][i];
        }
      EXPECT_EQ(changed_far, 0u) << e.name << " preset " << preset;
      EXPECT_GT(changed, 0u) << e.name << " preset " << preset;
    }
  // A smooth gradient below the edge threshold is not touched at all.
  RgbImage ramp = filled(32, 32, glm::vec3(0.0f));
  for (size_t i = 0; i < 32 * 32; ++i)
    ramp.set(i, glm::vec3(0.3f + 0.002f * float(i % 32)));
  const RgbImage ramp_aa = fxaa(FxaaStage{}, ramp);
  EXPECT_EQ(ramp_aa.rgb[0], ramp.rgb[0]);
}

RgbImage noisy_scene(int size) {
  RgbImage image = filled(size, size, glm::vec3(0.0f));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 4.0f);
  for (size_t i = 0; i < size_t(size * size); ++i)
    image.set(i, glm::vec3(u(rng), u(rng), u(rng)) * ((i / 7) % 3 == 0 ? 8.0f : 0.2f));
  return image;
}

// A 32 x 32 G-buffer: view depth 5 left of x = 16 and 10 right of it, or one slanted plane; normals
// turned by 90 degrees below y = 16 when `crease`.
PostGBuffer step_gbuffer(bool depth_step, bool crease) {
  PostGBuffer g;
  g.width = g.height = 32;
  g.view_depth.resize(32 * 32);
  for (auto &n : g.normal)
    n.resize(32 * 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const size_t i = size_t(y * 32 + x);
      g.view_depth[i] = depth_step ? (x < 16 ? 5.0f : 10.0f) : 5.0f + 0.25f * float(x);
      const glm::vec3 n = crease && y >= 16 ? glm::vec3(0, 1, 0) : glm::vec3(0, 0, 1);
      for (size_t c = 0; c < 3; ++c)
        g.normal[c][i] = n[int(c)];
    }
  return g;
}

TEST(Post, TheEdgeBlurTouchesOnlyPixelsNextToGBufferDiscontinuities) {
  const RgbImage image = noisy_scene(32);
  // A slanted plane has no edge: nothing changes inside. At the image's border, clamped addressing
  // repeats the edge depth, which the second difference sees as a crease, as on a GPU.
  const RgbImage plane = edge_blur(EdgeBlurStage{}, image, step_gbuffer(false, false));
  for (int y = 0; y < 32; ++y)
    for (int x = 1; x < 31; ++x)
      EXPECT_EQ(plane.at(size_t(y * 32 + x)), image.at(size_t(y * 32 + x))) << x << ", " << y;
  EXPECT_NE(plane.at(0), image.at(0));
  const RgbImage blurred = edge_blur(EdgeBlurStage{}, image, step_gbuffer(true, true));
  size_t changed_next_to = 0, next_to = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      // Next to a discontinuity: the 3 x 3 neighbourhood crosses x = 16 or y = 16.
      const bool near_step = x == 15 || x == 16, near_crease = y == 15 || y == 16;
      const size_t i = size_t(y * 32 + x);
      const bool changed = blurred.at(i) != image.at(i);
      if (near_step || near_crease) {
        ++next_to;
        changed_next_to += changed;
      } else {
        EXPECT_FALSE(changed) << x << ", " << y;
      }
    }
  EXPECT_EQ(changed_next_to, next_to); // the noise changes under any blur
  // The sky (infinite depth, no normal) is smooth next to the sky: an all-sky G-buffer blurs nothing.
  PostGBuffer sky = step_gbuffer(true, false);
  std::fill(sky.view_depth.begin(), sky.view_depth.end(), INFINITY);
  for (auto &n : sky.normal)
    std::fill(n.begin(), n.end(), 0.0f);
  EXPECT_EQ(edge_blur(EdgeBlurStage{}, image, sky).rgb[0], image.rgb[0]);
  // kernel 0: no blur anywhere.
  EdgeBlurStage off;
  off.kernel = 0.0f;
  EXPECT_EQ(edge_blur(off, image, step_gbuffer(true, true)).rgb[1], image.rgb[1]);
  // Without a G-buffer the chain refuses the stage.
  EXPECT_THROW(apply_post_chain(parse_post_chain("edgeblur", "test"), image), Error);
}

TEST(Post, FxaaPresetsAreTheHeadersSteps) {
  EXPECT_EQ(fxaa_steps(10), (std::vector<float>{1.5f, 3.0f, 12.0f}));
  EXPECT_EQ(fxaa_steps(12), (std::vector<float>{1.0f, 1.5f, 2.0f, 4.0f, 12.0f}));
  EXPECT_EQ(fxaa_steps(29).size(), 12u);
  EXPECT_EQ(fxaa_steps(39).front(), 1.0f);
  EXPECT_EQ(fxaa_steps(39)[5], 1.5f);
  EXPECT_TRUE(fxaa_steps(16).empty());
  for (int p : {10, 11, 12, 13, 14, 15})
    EXPECT_EQ(fxaa_steps(p).back(), 12.0f) << p;
  for (int p = 20; p <= 29; ++p)
    EXPECT_EQ(fxaa_steps(p).size(), size_t(p - 17)) << p;
}

TEST(Post, TheChainIsParsedFromJsonOrItsCompactFormAlike) {
  const PostChain compact = parse_post_chain(
      "exposure:auto,key=0.25;bloom:gaussian,sigma=3;tonemap:reinhard-extended,white=4;fxaa:preset=23", "test");
  const PostChain json = parse_post_chain(R"({"stages": [
      {"stage": "exposure", "mode": "auto", "key": 0.25}, {"stage": "bloom", "method": "gaussian", "sigma": 3},
      {"stage": "tonemap", "curve": "reinhard-extended", "white": 4}, {"stage": "fxaa", "preset": 23}]})",
                                          "test");
  EXPECT_EQ(post_chain_json(compact), post_chain_json(json));
  ASSERT_EQ(compact.stages.size(), 4u);
  EXPECT_EQ(std::get<ExposureStage>(compact.stages[0]).key, 0.25f);
  EXPECT_EQ(std::get<BloomStage>(compact.stages[1]).sigma, 3.0f);
  EXPECT_EQ(std::get<ToneMapStage>(compact.stages[2]).white, 4.0f);
  EXPECT_EQ(std::get<FxaaStage>(compact.stages[3]).preset, 23);
  // The recorded JSON reads back to the same chain.
  EXPECT_EQ(post_chain_json(parse_post_chain(post_chain_json(json), "record")), post_chain_json(json));
}

TEST(Post, ABadChainNamesTheStageAndTheField) {
  const std::pair<const char *, const char *> refused[] = {
      {"blur:sigma=2", "stage 1: unknown stage \"blur\""},
      {"tonemap:reinhard,whit=4", "stage 1 (tonemap): unknown parameter \"whit\""},
      {"tonemap:reinhard,white=4", "\"white\" does not apply to curve reinhard"},
      {"tonemap:filmic", "\"curve\" must be one of reinhard, reinhard-extended"},
      {"exposure:manual,compensation=nan", "stage 1 (exposure): \"compensation\" must be a finite number"},
      {"exposure:manual,compensation=inf", "\"compensation\" must be a finite number"},
      {"exposure:manual,key=0.2", "\"key\" does not apply to mode manual"},
      {"exposure:auto,low_percentile=60,high_percentile=40", "must not exceed"},
      {"exposure;fxaa:preset=16", "stage 2 (fxaa): \"preset\" must be one of"},
      {"fxaa;fxaa", "stage 2 (fxaa): appears twice"},
      {"bloom:pyramid,levels=2.5", "\"levels\" must be a whole number"},
      {"bloom:pyramid,sigma=2", "\"sigma\" does not apply to method pyramid"},
      {"", "has no stages"},
      {R"({"stages": [{"stage": "exposure"}], "gamma": 2})", "unknown field \"gamma\""},
      {R"({"stages": [{"stage": "exposure", "key": "big"}]})", "\"key\" must be a number"},
      {R"({"stages": [)", "is not valid JSON"},
  };
  for (const auto &[text, message] : refused) {
    try {
      parse_post_chain(text, "chain.json");
      ADD_FAILURE() << text << " was accepted";
    } catch (const Error &e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << text << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("chain.json", 0), 0u) << e.what();
    }
  }
  // An exposure that is not finite: an image without a valid pixel has no log average.
  EXPECT_THROW(expose(ExposureStage{}, filled(4, 4, glm::vec3(NAN))), Error);
}

TEST(Post, TheChainGivesTheSameBytesForAnyThreadCount) {
  const PostChain chain = parse_post_chain("exposure:auto,high_percentile=99;bloom:pyramid,threshold=2;"
                                           "tonemap:reinhard-extended;fxaa:preset=39",
                                           "test");
  const RgbImage image = noisy_scene(131);
  PostResult results[2];
  for (int k = 0; k < 2; ++k) {
    ThreadArena arena(k == 0 ? 1 : 4);
    results[k] = arena.execute([&] { return apply_post_chain(chain, image); });
  }
  ASSERT_EQ(results[0].stages.size(), 4u);
  for (size_t s = 0; s < 4; ++s)
    for (size_t c = 0; c < 3; ++c)
      EXPECT_EQ(std::memcmp(results[0].stages[s].second.rgb[c].data(), results[1].stages[s].second.rgb[c].data(),
                            results[0].stages[s].second.rgb[c].size() * sizeof(float)),
                0)
          << results[0].stages[s].first;
  EXPECT_EQ(results[0].display[1], results[1].display[1]);
  EXPECT_EQ(results[0].measures, results[1].measures);
  for (const auto &[layer, out] : results[0].stages)
    for (const Plane<float> &p : out.rgb)
      for (float v : p)
        ASSERT_TRUE(std::isfinite(v)) << layer;
}

TEST(Post, TheDisplayImageIsTheLastStageEncoded) {
  const PostChain chain = parse_post_chain("exposure:manual;tonemap:reinhard", "test");
  const RgbImage image = filled(2, 1, glm::vec3(1.0f)); // Reinhard: 0.5
  PostChain gamma = chain;
  gamma.display = DisplayEncoding::Gamma22;
  EXPECT_EQ(apply_post_chain(chain, image).display[0][0], 188); // sRGB(0.5) = 0.7354 -> 187.5 -> 188
  EXPECT_EQ(apply_post_chain(gamma, image).display[0][0], 186); // 0.5^(1/2.2) = 0.7297 -> 186.1
}

using test::slurp;
int run(const std::string &args, const std::filesystem::path &err) { return test::run_dsr(args, err); }

TEST(Post, RenderAndPostWriteEachStagesLayerAndTheChain) {
  const auto dir = test::temp_dir("post_cli");
  const std::string scene = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf";
  const auto err = dir / "err.txt";
  const std::string chain = "\"exposure:auto;bloom:pyramid;tonemap:pbr-neutral;fxaa\"";
  // The edge blur reads the render's G-buffer: with render --post only.
  ASSERT_EQ(
      run("render " + scene + " --width 96 --height 64 -o " + (dir / "b.exr").string() + " --post \"tonemap;edgeblur\"",
          err),
      0)
      << slurp(err);
  EXPECT_NE(Imf::InputFile((dir / "b.exr").string().c_str()).header().channels().findChannel("post.edgeblur.G"),
            nullptr);
  ASSERT_EQ(run("render " + scene + " --width 96 --height 64 -o " + (dir / "r.exr").string() + " --post " + chain +
                    " --png " + (dir / "r.png").string(),
                err),
            0)
      << slurp(err);
  const Imf::InputFile rendered((dir / "r.exr").string().c_str());
  for (const char *c : {"R", "A", "post.exposed.R", "post.bloom.G", "post.tonemapped.B", "post.aa.R", "post.display.G"})
    EXPECT_NE(rendered.header().channels().findChannel(c), nullptr) << c;
  ASSERT_NE(rendered.header().findTypedAttribute<Imf::StringAttribute>("dsr:post"), nullptr);
  EXPECT_TRUE(std::filesystem::exists(dir / "r.png"));
  // dsr post on the beauty gives the same layers.
  ASSERT_EQ(run("post " + (dir / "r.exr").string() + " -o " + (dir / "p.exr").string() + " --chain " + chain, err), 0)
      << slurp(err);
  const Imf::InputFile posted((dir / "p.exr").string().c_str());
  EXPECT_NE(posted.header().channels().findChannel("post.aa.G"), nullptr);
  EXPECT_EQ(posted.header().typedAttribute<Imf::StringAttribute>("dsr:post").value(),
            rendered.header().typedAttribute<Imf::StringAttribute>("dsr:post").value());
  // Bad input: exit 2 and one line naming what is wrong.
  const std::pair<std::string, std::string> refused[] = {
      {"post " + (dir / "r.exr").string() + " -o " + (dir / "q.exr").string() + " --channels X,Y,Z --chain fxaa",
       "has no channel X"},
      {"post " + (dir / "r.exr").string() + " -o " + (dir / "q.exr").string() + " --chain tonemap:bogus",
       "--chain: stage 1 (tonemap): \"curve\" must be one of"},
      {"post " + (dir / "r.exr").string() + " -o " + (dir / "r.exr").string() + " --chain fxaa", "-o"},
      {"render " + scene + " -o " + (dir / "q.exr").string() + " --display srgb", "--display: needs --post"},
      {"post " + (dir / "r.exr").string() + " -o " + (dir / "q.exr").string() + " --chain edgeblur",
       "post stage edgeblur: needs the render's G-buffer"},
  };
  for (const auto &[args, message] : refused) {
    EXPECT_EQ(run(args, err), 2) << args;
    EXPECT_NE(slurp(err).find(message), std::string::npos) << args << ": " << slurp(err);
  }
}

} // namespace
} // namespace dsr
