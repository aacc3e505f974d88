// dsr compare on files written by OpenImageIO (not dsr) and by dsr: exact metrics for a known
// perturbation, each tolerance, NaN handling, the id-edge mask, size and channel mismatches.
#include <cmath>
#include <limits>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfTiledOutputFile.h>

#include "compare/compare_image.hpp"
#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "image_io/image_io.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int W = 37, H = 23;

// A float EXR written with OpenImageIO, as another renderer would write it.
std::filesystem::path write_exr(const std::string &name, const std::vector<std::string> &channels,
                                const std::vector<float> &interleaved, int w = W, int h = H) {
  OIIO::ImageSpec spec(w, h, int(channels.size()), OIIO::TypeDesc::FLOAT);
  spec.channelnames = channels;
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI(0, w, 0, h, 0, 1, 0, int(channels.size())), OIIO::TypeDesc::FLOAT, interleaved.data());
  const auto file = test::temp_dir("compare") / (name + ".exr");
  EXPECT_TRUE(buf.write(file.string())) << buf.geterror();
  return file;
}

std::vector<float> ramp(int channels) {
  std::vector<float> v(size_t(W) * H * size_t(channels));
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = 0.01f * float(i % 97) + 0.5f;
  return v;
}

const ErrorStats &channel(const CompareReport &r, const std::string &name) {
  for (const ErrorStats &s : r.channels)
    if (s.name == name) return s;
  throw std::runtime_error("no channel " + name);
}

TEST(Compare, IdenticalFilesPassWithZeroError) {
  const auto ref = write_exr("same", {"R", "G", "B"}, ramp(3));
  CompareOptions o;
  o.max_abs = 0.0;
  const CompareReport r = compare_images(ref, ref, o);
  EXPECT_TRUE(r.passed());
  EXPECT_EQ(r.pixels_compared, uint64_t(W) * H);
  for (const ErrorStats &s : r.channels) {
    EXPECT_EQ(s.max_abs, 0.0);
    EXPECT_EQ(s.rmse, 0.0);
    EXPECT_TRUE(std::isinf(s.psnr));
  }
}

TEST(Compare, AKnownPerturbationGivesTheExpectedMetrics) {
  std::vector<float> ref = ramp(3), test = ref;
  // Perturb G at three pixels by known amounts.
  const int px[3] = {5, 200, 700};
  const float delta[3] = {0.25f, -0.125f, 0.5f};
  for (int k = 0; k < 3; ++k)
    test[size_t(px[k]) * 3 + 1] += delta[k];
  const auto rf = write_exr("known_ref", {"R", "G", "B"}, ref), tf = write_exr("known_test", {"R", "G", "B"}, test);
  const CompareReport r = compare_images(tf, rf, {});
  const ErrorStats &g = channel(r, "G");
  // Independently: the errors as the float files hold them.
  double sum = 0.0, squares = 0.0, max_abs = 0.0, max_rel = 0.0;
  int max_at = -1;
  for (int k = 0; k < 3; ++k) {
    const double e = std::abs(double(test[size_t(px[k]) * 3 + 1]) - double(ref[size_t(px[k]) * 3 + 1]));
    sum += e;
    squares += e * e;
    if (e > max_abs) max_abs = e, max_at = px[k];
    max_rel = std::max(max_rel, e / std::max(std::abs(double(ref[size_t(px[k]) * 3 + 1])), 1e-3));
  }
  const double n = double(W) * H;
  EXPECT_DOUBLE_EQ(g.max_abs, max_abs);
  EXPECT_EQ(g.max_abs_x, max_at % W);
  EXPECT_EQ(g.max_abs_y, max_at / W);
  EXPECT_DOUBLE_EQ(g.max_rel, max_rel);
  EXPECT_NEAR(g.mean_abs, sum / n, 1e-15);
  EXPECT_NEAR(g.rmse, std::sqrt(squares / n), 1e-15);
  EXPECT_NEAR(g.psnr, 20.0 * std::log10(1.0 / std::sqrt(squares / n)), 1e-9);
  EXPECT_EQ(channel(r, "R").max_abs, 0.0);
  // The layer (R, G, B together) has G's maximum.
  ASSERT_EQ(r.layers.size(), 1u);
  EXPECT_DOUBLE_EQ(r.layers[0].max_abs, max_abs);
  // OpenImageIO's own compare gives the same maximum, mean and RMSE on G alone (its PSNR is
  // defined differently and is not compared).
  OIIO::ImageBuf a(tf.string()), b(rf.string());
  OIIO::ROI roi = a.roi();
  roi.chbegin = 1;
  roi.chend = 2;
  const OIIO::ImageBufAlgo::CompareResults oiio = OIIO::ImageBufAlgo::compare(a, b, 1.0f, 1.0f, roi);
  EXPECT_NEAR(oiio.maxerror, g.max_abs, 1e-12);
  EXPECT_NEAR(oiio.meanerror, g.mean_abs, 1e-12);
  EXPECT_NEAR(oiio.rms_error, g.rmse, 1e-12);
}

TEST(Compare, EachToleranceFailsWhenItShould) {
  std::vector<float> ref = ramp(1), test = ref;
  test[10] += 0.1f;  // abs 0.1
  test[20] += 0.02f; // abs 0.02
  const auto rf = write_exr("tol_ref", {"Y"}, ref), tf = write_exr("tol_test", {"Y"}, test);
  const auto run = [&](auto set) {
    CompareOptions o;
    set(o);
    return compare_images(tf, rf, o);
  };
  EXPECT_FALSE(run([](CompareOptions &o) { o.max_abs = 0.05; }).passed());
  EXPECT_TRUE(run([](CompareOptions &o) { o.max_abs = 0.11; }).passed());
  EXPECT_FALSE(run([](CompareOptions &o) { o.max_rel = 0.01; }).passed());
  EXPECT_TRUE(run([](CompareOptions &o) { o.max_rel = 0.5; }).passed());
  const double rmse = std::sqrt((0.1 * 0.1 + 0.02 * 0.02) / (double(W) * H));
  EXPECT_FALSE(run([&](CompareOptions &o) { o.rmse = rmse * 0.9; }).passed());
  EXPECT_TRUE(run([&](CompareOptions &o) { o.rmse = rmse * 1.1; }).passed());
  // Two pixels over 0.01: allowed 2 passes, 1 fails; 0.5% of 851 pixels is 4.
  EXPECT_TRUE(run([](CompareOptions &o) {
                o.max_abs = 0.01;
                o.allow_pixels = 2;
              }).passed());
  EXPECT_FALSE(run([](CompareOptions &o) {
                 o.max_abs = 0.01;
                 o.allow_pixels = 1;
               }).passed());
  EXPECT_TRUE(run([](CompareOptions &o) {
                o.max_abs = 0.01;
                o.allow_pixels = 0.5;
                o.allow_pixels_percent = true;
              }).passed());
  EXPECT_FALSE(run([](CompareOptions &o) {
                 o.max_abs = 0.01;
                 o.allow_pixels = 0.1;
                 o.allow_pixels_percent = true;
               }).passed());
}

TEST(Compare, NonFiniteValuesAreCountedNotAveraged) {
  std::vector<float> ref = ramp(1), test = ref;
  test[3] = std::numeric_limits<float>::quiet_NaN();
  test[4] = std::numeric_limits<float>::infinity();
  ref[5] = std::numeric_limits<float>::quiet_NaN();
  const auto rf = write_exr("nan_ref", {"Y"}, ref), tf = write_exr("nan_test", {"Y"}, test);
  CompareOptions o;
  o.max_abs = 1e-6;
  const CompareReport r = compare_images(tf, rf, o);
  const ErrorStats &y = channel(r, "Y");
  EXPECT_EQ(y.test_nan, 1u);
  EXPECT_EQ(y.test_inf, 1u);
  EXPECT_EQ(y.ref_nan, 1u);
  EXPECT_EQ(y.compared, uint64_t(W) * H - 3);
  EXPECT_EQ(y.max_abs, 0.0); // the finite values are equal
  EXPECT_TRUE(std::isfinite(y.rmse));
  EXPECT_EQ(r.pixels_over, 2u); // TEST's NaN and inf where REF is finite; REF's own NaN is not TEST's fault
  EXPECT_FALSE(r.passed());
}

TEST(Compare, SizeAndChannelMismatchesNameTheProblem) {
  const auto a = write_exr("size_a", {"R"}, ramp(1)),
             b = write_exr("size_b", {"R"}, std::vector<float>(10 * 10), 10, 10);
  try {
    compare_images(a, b, {});
    FAIL() << "different sizes accepted";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("37x23"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("10x10"), std::string::npos) << e.what();
  }
  const auto rgb = write_exr("chan_rgb", {"R", "G", "B"}, ramp(3)), y = write_exr("chan_y", {"Y"}, ramp(1));
  try {
    compare_images(y, rgb, {});
    FAIL() << "missing channel accepted";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("no channel 'R'"), std::string::npos) << e.what();
  }
  CompareOptions mapped;
  mapped.channels = {"R"};
  mapped.map = {{"Y", "R"}};
  EXPECT_NO_THROW(compare_images(y, rgb, mapped)); // --map Y=R
}

TEST(Compare, TriangleEdgesLeaveOutPixelsAtIdChanges) {
  // A dsr render has an id layer; with ignore_edges=triangles every pixel whose 3x3 neighbourhood
  // holds another id.inst or id.prim is left out, and counted.
  const auto dir = test::temp_dir("compare");
  const std::string out = (dir / "room.exr").string();
  ASSERT_EQ(std::system((std::string(DSR_CLI) + " render " + DSR_SOURCE_DIR +
                         "/scenes/default/room.gltf --camera view --width 96 --height 64 --aov id -o " + out)
                            .c_str()),
            0);
  CompareOptions o;
  o.ignore_edges = EdgeMask::Triangles;
  o.all_pixels = true;
  const CompareReport r = compare_images(out, out, o);
  // Independently from the id channels.
  OIIO::ImageBuf buf(out);
  const int inst = buf.spec().channelindex("id.inst"), prim = buf.spec().channelindex("id.prim");
  ASSERT_GE(inst, 0);
  std::vector<uint32_t> ids(size_t(96) * 64 * 2);
  buf.get_pixels(OIIO::ROI(0, 96, 0, 64, 0, 1, inst, inst + 1), OIIO::TypeDesc::UINT32, ids.data());
  buf.get_pixels(OIIO::ROI(0, 96, 0, 64, 0, 1, prim, prim + 1), OIIO::TypeDesc::UINT32, ids.data() + 96 * 64);
  uint64_t expected = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      bool edge = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = std::clamp(x + dx, 0, 95), ny = std::clamp(y + dy, 0, 63);
          for (int k = 0; k < 2; ++k)
            edge = edge || ids[size_t(k) * 96 * 64 + size_t(ny) * 96 + size_t(nx)] !=
                               ids[size_t(k) * 96 * 64 + size_t(y) * 96 + size_t(x)];
        }
      expected += edge;
    }
  EXPECT_GT(expected, 300u);
  EXPECT_EQ(r.left_out.triangle, expected);
  EXPECT_EQ(r.pixels_compared, uint64_t(96) * 64 - expected);
}

// Files as an image tool writes them: OpenImageIO's own pattern fill (what `oiiotool --pattern
// constant` does), saved as float EXR and TIFF.
TEST(Compare, FilesWrittenByOpenImageIOsPatternFill) {
  const auto dir = test::temp_dir("compare");
  const auto fill = [&](const std::string &name, std::initializer_list<float> colour, OIIO::TypeDesc type) {
    OIIO::ImageBuf buf(OIIO::ImageSpec(32, 16, 3, type));
    const std::vector<float> values(colour);
    EXPECT_TRUE(OIIO::ImageBufAlgo::fill(buf, values));
    const std::string file = (dir / name).string();
    EXPECT_TRUE(buf.write(file)) << buf.geterror();
    return std::filesystem::path(file);
  };
  const auto a = fill("oiio_a.exr", {0.5f, 0.25f, 0.125f}, OIIO::TypeDesc::FLOAT);
  const auto b = fill("oiio_b.exr", {0.5f, 0.375f, 0.125f}, OIIO::TypeDesc::FLOAT);
  const CompareReport r = compare_images(b, a, {});
  EXPECT_EQ(channel(r, "R").max_abs, 0.0);
  EXPECT_EQ(channel(r, "G").max_abs, 0.125);
  EXPECT_EQ(channel(r, "G").rmse, 0.125);
  EXPECT_EQ(channel(r, "G").max_rel, 0.5);
  EXPECT_EQ(r.pixels_compared, 32u * 16u);
  // A float TIFF reads the same; a 16-bit one holds display codes and is refused as linear.
  const CompareReport rt = compare_images(fill("oiio_b.tif", {0.5f, 0.375f, 0.125f}, OIIO::TypeDesc::FLOAT), a, {});
  EXPECT_EQ(channel(rt, "G").max_abs, 0.125);
  EXPECT_THROW(compare_images(fill("oiio_c.tif", {0.5f, 0.375f, 0.125f}, OIIO::TypeDesc::UINT16), a, {}), Error);
}

// The relative error is |t - r| / max(|r|, rel_floor): near-zero references are judged by the
// floor, and the floor is the option's, not a constant.
TEST(Compare, RelativeErrorUsesTheGivenFloor) {
  std::vector<float> ref(size_t(W) * H, 1e-5f), test = ref;
  test[7] = 2e-5f; // |t - r| = 1e-5
  const auto rf = write_exr("floor_ref", {"Y"}, ref), tf = write_exr("floor_test", {"Y"}, test);
  CompareOptions o;
  o.max_rel = 0.1;
  const CompareReport by_default = compare_images(tf, rf, o); // floor 1e-3: 1e-5 / 1e-3 = 0.01
  EXPECT_TRUE(by_default.passed());
  EXPECT_NEAR(channel(by_default, "Y").max_rel, 0.01, 1e-4);
  o.rel_floor = 1e-6; // the reference itself: 1e-5 / 1e-5 = 1
  const CompareReport fine = compare_images(tf, rf, o);
  EXPECT_FALSE(fine.passed());
  EXPECT_NEAR(channel(fine, "Y").max_rel, 1.0, 1e-3);
  o.rel_floor = 1.0; // 1e-5 / 1
  EXPECT_NEAR(channel(compare_images(tf, rf, o), "Y").max_rel, 1e-5, 1e-8);
}

// A pixel is over a tolerance when any of its channels is, whichever channel that is; the RMSE
// check takes the worst channel.
TEST(Compare, APixelIsOverWhenAnyChannelIsOver) {
  const std::vector<float> ref = ramp(3);
  for (int over_channel = 0; over_channel < 3; ++over_channel) {
    std::vector<float> test = ref;
    test[size_t(5 * 3 + over_channel)] += 0.5f;
    const auto rf = write_exr("any_ref", {"R", "G", "B"}, ref);
    const auto tf = write_exr("any_test_" + std::to_string(over_channel), {"R", "G", "B"}, test);
    CompareOptions o;
    o.max_abs = 0.1;
    const CompareReport r = compare_images(tf, rf, o);
    EXPECT_FALSE(r.passed()) << "channel " << over_channel;
    EXPECT_EQ(r.pixels_over, 1u) << "channel " << over_channel;
    CompareOptions by_rmse;
    by_rmse.rmse = 0.5 / std::sqrt(double(W) * H) * 0.9; // the over channel's RMSE is 0.5 / sqrt(n)
    EXPECT_FALSE(compare_images(tf, rf, by_rmse).passed()) << "channel " << over_channel;
  }
}

TEST(Compare, CliExitsOneWhenAToleranceIsExceeded) {
  std::vector<float> ref = ramp(1), test = ref;
  test[7] += 1.0f;
  const auto rf = write_exr("cli_ref", {"Y"}, ref), tf = write_exr("cli_test", {"Y"}, test);
  const std::string base = std::string(DSR_CLI) + " compare " + tf.string() + " " + rf.string();
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --max-abs 0.5 > /dev/null").c_str())), 1);
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --max-abs 2 > /dev/null").c_str())), 0);
  const auto heat = test::temp_dir("compare") / "heat.png";
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --heatmap " + heat.string() + " > /dev/null").c_str())), 0);
  EXPECT_TRUE(std::filesystem::exists(heat));
  EXPECT_EQ(WEXITSTATUS(std::system((base + " --allow-pixels x > /dev/null 2>&1").c_str())), 2);
}

// Every input the EXR fuzzer once failed on (fuzz/regression/exr, see tools/fuzz.sh) now gives a
// result or a dsr::Error, quickly and without a large allocation: its JSON report is written too
// (invalid UTF-8 in a channel name once made it throw).
TEST(Compare, FuzzRegressionInputsAreAnsweredNotCrashedOn) {
  const std::vector<std::filesystem::path> files = test::fuzz_regression_inputs("exr");
  for (const auto &file : files) {
    SCOPED_TRACE(file.string());
    CompareOptions options;
    options.max_memory = uint64_t(256) << 20;
    try {
      const CompareReport report = compare_images(file, file, options);
      EXPECT_FALSE(report.to_json().empty());
    } catch (const Error &e) {
      EXPECT_NE(std::string(e.what()).find(file.filename().string()), std::string::npos) << e.what();
    }
  }
  EXPECT_GE(files.size(), 2u);
}

// dsr compare reads OpenEXR files with OpenEXR itself and every other format through
// OpenImageIO: for an EXR, the two give the same image — channel names in the same order, the same
// types, every value and id bit for bit — whatever its windows, tiling, channel types and names.
TEST(Compare, ExrReadNativelyEqualsOpenImageIoRead) {
  const auto dir = test::temp_dir("compare_native_exr");
  const std::string room = std::string(DSR_SOURCE_DIR) + "/scenes/default/room.gltf --camera 0";
  ASSERT_EQ(std::system((std::string(DSR_CLI) + " render " + room + " --width 40 --height 30 --aov all -o " +
                         (dir / "all.exr").string() + " 2>/dev/null")
                            .c_str()),
            0);
  ASSERT_EQ(std::system((std::string(DSR_CLI) + " render " + room + " --width 40 --height 30 --half --aov Z -o " +
                         (dir / "half.exr").string() + " 2>/dev/null")
                            .c_str()),
            0);
  // Tiled, a data window offset from a larger display window, mixed types, names OpenImageIO
  // reorders (an XYZ layer, RGBA suffixes, Y and Z without X).
  {
    const int w = 37, h = 21;
    Imf::Header header(Imath::Box2i({-4, -3}, {50, 30}), Imath::Box2i({3, 2}, {3 + w - 1, 2 + h - 1}));
    header.setTileDescription(Imf::TileDescription(16, 8));
    const char *names[] = {"A",   "B",   "G",   "R",      "Z",      "depth.Y", "depth.Z",
                           "n.X", "n.Y", "n.Z", "rgba.A", "rgba.R", "x.id",    "zeta"};
    std::vector<std::vector<uint32_t>> planes;
    Imf::FrameBuffer fb;
    uint32_t state = 1;
    for (const char *name : names) {
      const Imf::PixelType type = std::string(name) == "x.id" ? Imf::UINT : (name[0] == 'G' ? Imf::HALF : Imf::FLOAT);
      header.channels().insert(name, Imf::Channel(type));
      planes.emplace_back(size_t(w) * size_t(h));
      for (size_t k = 0; k < planes.back().size(); ++k) {
        uint32_t &v = planes.back()[k];
        state = state * 1664525u + 1013904223u;
        const float f = float(state >> 8) / float(1 << 24) * 8.0f - 4.0f;
        if (type == Imf::UINT)
          v = k % 2 ? state : 0xFFFFFFFFu - uint32_t(k); // near the top too, where roundings differ
        else if (type == Imf::HALF)
          v = Imath::half(f).bits();
        else
          std::memcpy(&v, &f, 4);
      }
      const size_t pixel = type == Imf::HALF ? 2 : 4;
      std::vector<uint32_t> &plane = planes.back();
      if (type == Imf::HALF) { // pack the halves
        std::vector<uint32_t> packed((plane.size() + 1) / 2);
        std::memcpy(packed.data(), std::vector<uint16_t>(plane.begin(), plane.end()).data(), plane.size() * 2);
        plane = packed;
      }
      fb.insert(name,
                Imf::Slice(type, reinterpret_cast<char *>(plane.data()) - (3 + 2 * ptrdiff_t(w)) * ptrdiff_t(pixel),
                           pixel, pixel * size_t(w)));
    }
    Imf::TiledOutputFile out((dir / "tiled.exr").c_str(), header);
    out.setFrameBuffer(fb);
    out.writeTiles(0, out.numXTiles() - 1, 0, out.numYTiles() - 1);
  }
  std::vector<std::filesystem::path> files = {dir / "all.exr", dir / "half.exr", dir / "tiled.exr"};
  for (const char *gpu : {"BoxTextured", "DamagedHelmet", "MetalRoughSpheresNoTextures"})
    files.push_back(std::filesystem::path(DSR_SOURCE_DIR) / "tests/data/gpu-images" / gpu / "llvmpipe.exr");
  for (const auto &file : files) {
    SCOPED_TRACE(file.string());
    MemoryBudget budget_a(uint64_t(1) << 30, "test"), budget_b(uint64_t(1) << 30, "test");
    const CompareImage native = read_compare_image(file, budget_a);
    const CompareImage oiio = image_io("the test").read_image(file, budget_b);
    ASSERT_EQ(native.width, oiio.width);
    ASSERT_EQ(native.height, oiio.height);
    ASSERT_EQ(native.channels.size(), oiio.channels.size());
    for (size_t c = 0; c < native.channels.size(); ++c) {
      const ImageChannel &a = native.channels[c], &b = oiio.channels[c];
      EXPECT_EQ(a.name, b.name) << c;
      EXPECT_EQ(a.integer_id, b.integer_id) << a.name;
      EXPECT_EQ(a.code_bits, b.code_bits) << a.name;
      EXPECT_EQ(a.ids, b.ids) << a.name;
      ASSERT_EQ(a.values.size(), b.values.size()) << a.name;
      EXPECT_EQ(std::memcmp(a.values.data(), b.values.data(), a.values.size() * 4), 0) << a.name;
    }
  }
}

} // namespace
} // namespace dsr
