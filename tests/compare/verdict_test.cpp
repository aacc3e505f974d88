// dsr compare's verdicts cannot pass by accident: no tolerance checks nothing; the silhouette mask
// keeps an object's interior; a mask that leaves out too much fails; shift tolerance forgives a
// moved edge and not a wrong colour; display code values; images as GPU renderers write them.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

constexpr int W = 40, H = 30;
constexpr uint32_t kNone = 0xFFFFFFFFu;

// A dsr-like reference, written with OpenImageIO: beauty R G B A, Z and the uint ids.
struct RefImage {
  std::vector<float> rgba = std::vector<float>(size_t(W) * H * 4, 0.0f);
  std::vector<float> z = std::vector<float>(size_t(W) * H, INFINITY);
  std::vector<uint32_t> inst = std::vector<uint32_t>(size_t(W) * H, kNone), mat = inst, prim = inst;

  void cover(int x, int y, float value, uint32_t instance, uint32_t material, uint32_t triangle, float depth) {
    const size_t i = size_t(y) * W + size_t(x);
    for (int c = 0; c < 3; ++c)
      rgba[i * 4 + size_t(c)] = value;
    rgba[i * 4 + 3] = 1.0f;
    z[i] = depth;
    inst[i] = instance;
    mat[i] = material;
    prim[i] = triangle;
  }

  std::filesystem::path write(const std::string &name, float scale = 1.0f) const {
    OIIO::ImageSpec spec(W, H, 8, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"R", "G", "B", "A", "Z", "id.inst", "id.mat", "id.prim"};
    spec.channelformats.assign(5, OIIO::TypeFloat);
    spec.channelformats.resize(8, OIIO::TypeUInt32);
    // Native interleaved layout: 5 floats then 3 uints per pixel.
    std::vector<unsigned char> data(size_t(W) * H * 32);
    for (size_t i = 0; i < size_t(W) * H; ++i) {
      float f[5] = {rgba[i * 4] * scale, rgba[i * 4 + 1] * scale, rgba[i * 4 + 2] * scale, rgba[i * 4 + 3], z[i]};
      uint32_t u[3] = {inst[i], mat[i], prim[i]};
      std::memcpy(&data[i * 32], f, 20);
      std::memcpy(&data[i * 32 + 20], u, 12);
    }
    const auto file = test::temp_dir("verdict") / (name + ".exr");
    auto out = OIIO::ImageOutput::create(file.string());
    EXPECT_TRUE(out && out->open(file.string(), spec));
    EXPECT_TRUE(out->write_image(OIIO::TypeDesc::UNKNOWN, data.data()));
    out->close();
    return file;
  }
};

// One object (instance 0, material 0) over [8, 32) x [6, 24), a different triangle at every pixel
// (a dense mesh), value 0.5, depth 2.
RefImage dense_object() {
  RefImage r;
  for (int y = 6; y < 24; ++y)
    for (int x = 8; x < 32; ++x)
      r.cover(x, y, 0.5f, 0, 0, uint32_t(y * W + x), 2.0f);
  return r;
}

std::filesystem::path write_rgb(const std::string &name, const std::vector<float> &rgb, const std::string &ext,
                                OIIO::TypeDesc type = OIIO::TypeDesc::FLOAT) {
  OIIO::ImageSpec spec(W, H, 3, type);
  OIIO::ImageBuf buf(spec);
  buf.set_pixels(OIIO::ROI(0, W, 0, H, 0, 1, 0, 3), OIIO::TypeDesc::FLOAT, rgb.data());
  const auto file = test::temp_dir("verdict") / (name + ext);
  EXPECT_TRUE(buf.write(file.string(), type)) << buf.geterror();
  return file;
}

std::string run(const std::string &args, int *status) {
  const auto out = test::temp_dir("verdict") / "stdout.txt";
  const int rc = std::system((std::string(DSR_CLI) + " compare " + args + " > " + out.string() + " 2>&1").c_str());
  *status = WEXITSTATUS(rc);
  std::ifstream in(out);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(CompareVerdict, NoToleranceChecksNothingAndSaysSo) {
  const RefImage ref = dense_object();
  const auto r = ref.write("plain"), bright = ref.write("bright", 10.0f);
  const CompareReport report = compare_images(bright, r, {});
  EXPECT_EQ(report.verdict(), Verdict::NotChecked);
  EXPECT_FALSE(report.passed());
  EXPECT_NE(report.summary().find("no tolerance given: nothing was checked"), std::string::npos);
  EXPECT_EQ(report.summary().find("PASSED"), std::string::npos);
  int status = -1;
  const std::string out = run(bright.string() + " " + r.string(), &status);
  EXPECT_EQ(status, 0);
  EXPECT_NE(out.find("nothing was checked"), std::string::npos) << out;
  EXPECT_EQ(out.find("PASSED"), std::string::npos) << out;
}

// The false pass of a dense mesh: every covered pixel is at a triangle edge, so the triangle mask
// leaves them all out, and a 10x brighter image must still fail, by min_compared.
TEST(CompareVerdict, TenTimesBrighterDenseMeshFailsUnderEveryMask) {
  const RefImage ref = dense_object();
  const auto r = ref.write("dense"), bright = ref.write("dense_bright", 10.0f);
  CompareOptions o;
  o.max_abs = 0.01;
  o.ignore_edges = EdgeMask::Triangles;
  CompareReport t = compare_images(bright, r, o);
  EXPECT_EQ(t.pixels_counted, 24u * 18u);
  EXPECT_EQ(t.pixels_compared, 0u);
  EXPECT_EQ(t.left_out.triangle, 24u * 18u);
  EXPECT_EQ(t.verdict(), Verdict::Failed);
  bool min_compared_failed = false;
  for (const Check &c : t.checks)
    if (c.tolerance == "min_compared") min_compared_failed = !c.passed;
  EXPECT_TRUE(min_compared_failed);
  // Silhouettes: the interior (22 x 16) is compared and fails by max_abs; the ring at the
  // coverage edge is left out by the coverage rule.
  o.ignore_edges = EdgeMask::Silhouettes;
  const CompareReport s = compare_images(bright, r, o);
  EXPECT_EQ(s.left_out.coverage, 24u * 18u - 22u * 16u);
  EXPECT_EQ(s.pixels_compared, 22u * 16u);
  EXPECT_EQ(s.verdict(), Verdict::Failed);
  EXPECT_EQ(s.checks[0].tolerance, "max_abs");
  EXPECT_FALSE(s.checks[0].passed);
  // The same image passes against itself, and the verdict names what decided it.
  const CompareReport same = compare_images(r, r, o);
  EXPECT_EQ(same.verdict(), Verdict::Passed);
  EXPECT_NE(same.summary().find("PASSED (decided by max_abs 0.01, min_compared 50)"), std::string::npos)
      << same.summary();
  // The CLI: exit 1 for the bright image with --ignore-edges (silhouettes) and with =triangles.
  int status = -1;
  run(bright.string() + " " + r.string() + " --max-abs 0.01 --ignore-edges", &status);
  EXPECT_EQ(status, 1);
  const std::string out = run(bright.string() + " " + r.string() + " --max-abs 0.01 --ignore-edges=triangles", &status);
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("FAILED  min_compared"), std::string::npos) << out;
}

// The false pass first seen on a real scan: Igea 10x too bright passed --ignore-edges when the
// mask left out every triangle edge. Now the silhouette mask compares its interior and fails, and
// the triangle mask fails by min_compared.
TEST(CompareVerdict, TenTimesBrighterIgeaFails) {
  const auto dir = test::temp_dir("verdict");
  const std::string ref = (dir / "igea.exr").string(), bright = (dir / "igea_bright.exr").string();
  ASSERT_EQ(std::system((std::string(DSR_CLI) + " render " + test::scene_file("Igea").string() +
                         " --width 160 --height 120 --shadows none --aov id,Z -o " + ref + " 2> /dev/null")
                            .c_str()),
            0);
  OIIO::ImageBuf buf(ref);
  ASSERT_TRUE(buf.read(0, 0, true));
  OIIO::ImageBuf scaled = buf;
  for (OIIO::ImageBuf::Iterator<float> it(scaled); !it.done(); ++it)
    for (int c = 0; c < 3; ++c)
      it[c] = it[c] * 10.0f;
  ASSERT_TRUE(scaled.write(bright));
  CompareOptions o;
  o.max_abs = 0.01;
  o.ignore_edges = EdgeMask::Silhouettes;
  const CompareReport s = compare_images(bright, ref, o);
  EXPECT_EQ(s.verdict(), Verdict::Failed) << s.summary();
  EXPECT_GT(double(s.pixels_compared), 0.5 * double(s.pixels_counted)) << s.summary();
  EXPECT_GT(s.pixels_over, s.pixels_compared / 2) << s.summary();
  o.ignore_edges = EdgeMask::Triangles;
  const CompareReport t = compare_images(bright, ref, o);
  EXPECT_EQ(t.verdict(), Verdict::Failed) << t.summary();
  EXPECT_LT(double(t.pixels_compared), 0.5 * double(t.pixels_counted)) << t.summary();
}

TEST(CompareVerdict, SilhouetteRulesCountEachEdgeKind) {
  RefImage ref = dense_object();
  // The right half is a second material; a depth step inside the left half at x = 14 | 15.
  for (int y = 6; y < 24; ++y)
    for (int x = 8; x < 32; ++x) {
      const size_t i = size_t(y) * W + size_t(x);
      if (x >= 20) ref.mat[i] = 1;
      if (x >= 15 && x < 20) ref.z[i] = 2.5f; // a 25 % jump
      if (x >= 26) ref.inst[i] = 1;           // a second instance, same material 1
    }
  const auto r = ref.write("kinds");
  CompareOptions o;
  o.ignore_edges = EdgeMask::Silhouettes;
  const CompareReport a = compare_images(r, r, o);
  // Interior rows 7..22 (16 rows); columns left out: material edge 19|20 (2 columns), instance
  // edge 25|26 (2), depth edge 14|15 (2); the coverage ring is all of rows 6 and 23 and columns 8, 31.
  EXPECT_EQ(a.left_out.coverage, 24u * 18u - 22u * 16u);
  EXPECT_EQ(a.left_out.material, 2u * 16u);
  EXPECT_EQ(a.left_out.instance, 2u * 16u);
  EXPECT_EQ(a.left_out.depth, 2u * 16u);
  EXPECT_TRUE(a.left_out.depth_rule);
  // The rule is |Z(x-1) + Z(x+1) - 2 Z(x)| > edge_depth Z(x): the 0.5 m step is 0.25 of Z = 2 and
  // 0.2 of Z = 2.5, so 0.1 still leaves both columns out and 0.3 keeps them.
  o.edge_depth = 0.1;
  EXPECT_EQ(compare_images(r, r, o).left_out.depth, 2u * 16u);
  o.edge_depth = 0.3;
  EXPECT_EQ(compare_images(r, r, o).left_out.depth, 0u);
  // Per-material breakdown: material 1's pixels, all errors in material 1.
  RefImage test = ref;
  for (size_t i = 0; i < test.rgba.size() / 4; ++i)
    if (test.mat[i] == 1) test.rgba[i * 4] += 0.25f;
  const auto t = test.write("kinds_test");
  CompareOptions plain;
  const CompareReport m = compare_images(t, r, plain);
  ASSERT_EQ(m.materials.size(), 2u);
  EXPECT_EQ(m.materials[0].name, "0");
  EXPECT_EQ(m.materials[0].max_abs, 0.0);
  EXPECT_EQ(m.materials[1].compared, 12u * 18u);
  EXPECT_FLOAT_EQ(float(m.materials[1].max_abs), 0.25f);
  ASSERT_EQ(m.instances.size(), 2u);
  EXPECT_EQ(m.instances[1].compared, 6u * 18u);
  // The JSON report says the same.
  EXPECT_NE(m.to_json().find("\"materials\""), std::string::npos);
}

TEST(CompareVerdict, ShiftToleranceForgivesAMovedEdgeNotAWrongColour) {
  std::vector<float> ref(size_t(W) * H * 3, 0.0f), shifted = ref, wrong;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        ref[(size_t(y) * W + size_t(x)) * 3 + size_t(c)] = x >= 20 ? 1.0f : 0.1f;
        shifted[(size_t(y) * W + size_t(x)) * 3 + size_t(c)] = x >= 21 ? 1.0f : 0.1f;
      }
  wrong = ref;
  wrong[(size_t(5) * W + 5) * 3 + 1] = 0.3f; // a wrong colour in a flat region
  const auto r = write_rgb("edge_ref", ref, ".exr"), s = write_rgb("edge_shift", shifted, ".exr"),
             w = write_rgb("edge_wrong", wrong, ".exr");
  CompareOptions o;
  o.max_abs = 0.01;
  EXPECT_EQ(compare_images(s, r, o).pixels_over, uint64_t(H)); // one column
  o.shift_tolerance = 1;
  const CompareReport shifted_ok = compare_images(s, r, o);
  EXPECT_TRUE(shifted_ok.passed()) << shifted_ok.summary();
  EXPECT_EQ(shifted_ok.pixel_error.max_abs, 0.0);
  const CompareReport wrong_fails = compare_images(w, r, o);
  EXPECT_FALSE(wrong_fails.passed());
  EXPECT_EQ(wrong_fails.pixels_over, 1u);
  EXPECT_FLOAT_EQ(float(wrong_fails.channels[1].max_abs), 0.2f);
  // An edge shifted by two pixels is not forgiven by a tolerance of 1.
  std::vector<float> two = ref;
  for (int y = 0; y < H; ++y)
    for (int x = 20; x < 22; ++x)
      for (int c = 0; c < 3; ++c)
        two[(size_t(y) * W + size_t(x)) * 3 + size_t(c)] = 0.1f;
  EXPECT_EQ(compare_images(write_rgb("edge_two", two, ".exr"), r, o).pixels_over, uint64_t(H));
  // The window is (2N+1)^2: a horizontal edge moved a row up or down is forgiven too.
  std::vector<float> rows(size_t(W) * H * 3), up = rows, down = rows;
  for (int y = 0; y < H; ++y)
    for (size_t i = size_t(y) * W * 3; i < size_t(y + 1) * W * 3; ++i) {
      rows[i] = y >= 10 ? 1.0f : 0.1f;
      up[i] = y >= 9 ? 1.0f : 0.1f;
      down[i] = y >= 11 ? 1.0f : 0.1f;
    }
  const auto rows_ref = write_rgb("rows_ref", rows, ".exr");
  EXPECT_TRUE(compare_images(write_rgb("rows_up", up, ".exr"), rows_ref, o).passed());
  EXPECT_TRUE(compare_images(write_rgb("rows_down", down, ".exr"), rows_ref, o).passed());
}

TEST(CompareVerdict, DisplayCodesAndEightBitInputs) {
  // Linear 0.5 is sRGB code round(255 (1.055 0.5^(1/2.4) - 0.055)) = 188 and gamma-2.2 code
  // round(255 0.5^(1/2.2)) = 186; 0.0 is 0; 2.0 clamps to 255.
  std::vector<float> linear(size_t(W) * H * 3, 0.5f);
  linear[0] = 0.0f;
  linear[1] = 2.0f;
  const auto ref = write_rgb("display_ref", linear, ".exr");
  auto png_of = [&](const std::string &name, int code, int code0, int code1) {
    std::vector<float> v(size_t(W) * H * 3, float(code) / 255.0f);
    v[0] = float(code0) / 255.0f;
    v[1] = float(code1) / 255.0f;
    return write_rgb(name, v, ".png", OIIO::TypeDesc::UINT8);
  };
  CompareOptions o;
  o.display = DisplayEncoding::Srgb;
  o.max_codes = 0;
  EXPECT_TRUE(compare_images(png_of("srgb188", 188, 0, 255), ref, o).passed());
  const CompareReport one_off = compare_images(png_of("srgb189", 189, 0, 255), ref, o);
  EXPECT_FALSE(one_off.passed());
  EXPECT_EQ(one_off.channels[0].max_abs, 1.0);
  o.max_codes = 1;
  EXPECT_TRUE(compare_images(png_of("srgb189b", 189, 0, 255), ref, o).passed());
  o.max_codes = 0;
  o.display = DisplayEncoding::Gamma22;
  EXPECT_TRUE(compare_images(png_of("g186", 186, 0, 255), ref, o).passed());
  EXPECT_FALSE(compare_images(png_of("g188", 188, 0, 255), ref, o).passed());
  // 10-bit codes of two float images: 0.5 -> round(1023 * 0.7297400) = 747.
  o.display_bits = 10;
  std::vector<float> near = linear;
  near[3] = 0.5005f; // 0.5005^(1/2.2) * 1023 = 746.9: the same code
  EXPECT_TRUE(compare_images(write_rgb("ten_bits", near, ".exr"), ref, o).passed());
  // An 8-bit image never compared as linear, nor against another bit depth.
  CompareOptions linear_o;
  linear_o.max_abs = 0.01;
  try {
    compare_images(png_of("as_linear", 188, 0, 255), ref, linear_o);
    FAIL() << "an 8-bit PNG was compared as linear";
  } catch (const Error &e) {
    EXPECT_NE(std::string(e.what()).find("as_linear.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("8-bit display code values"), std::string::npos) << e.what();
  }
  EXPECT_THROW(compare_images(png_of("ten", 188, 0, 255), ref, o), Error); // 8-bit codes, 10 bits asked
  int status = -1;
  const std::string png = png_of("cli", 188, 0, 255).string();
  std::string out = run(png + " " + ref.string() + " --display linear --max-abs 0.1", &status);
  EXPECT_EQ(status, 2);
  EXPECT_NE(out.find("cli.png"), std::string::npos) << out;
  out = run(png + " " + ref.string() + " --display srgb8 --max-codes 1", &status);
  EXPECT_EQ(status, 2) << out;
  out = run(png + " " + ref.string() + " --display srgb --max-abs 1", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("--max-codes"), std::string::npos) << out;
  out = run(png + " " + ref.string() + " --display srgb --max-codes 0", &status);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("PASSED (decided by max_codes 0"), std::string::npos) << out;
}

TEST(CompareVerdict, PfmRowsRunBottomUp) {
  // A PFM written by hand as the format defines it: "PF", size, negative scale for little
  // endian, then the rows from the bottom of the image up. The top row is marked.
  std::vector<float> rgb(size_t(W) * H * 3, 0.25f);
  for (int x = 0; x < W; ++x)
    rgb[size_t(x) * 3] = 1.0f; // top row: R = 1
  const auto exr = write_rgb("pfm_ref", rgb, ".exr");
  const auto pfm = test::temp_dir("verdict") / "bottom_up.pfm";
  {
    std::ofstream out(pfm, std::ios::binary);
    out << "PF\n" << W << " " << H << "\n-1.0\n";
    for (int y = H - 1; y >= 0; --y)
      out.write(reinterpret_cast<const char *>(&rgb[size_t(y) * W * 3]), std::streamsize(W * 3 * sizeof(float)));
  }
  CompareOptions o;
  o.max_abs = 0.0;
  const CompareReport r = compare_images(pfm, exr, o);
  EXPECT_TRUE(r.passed()) << r.summary();
}

TEST(CompareVerdict, DataWindowsAreComparedWhereTheyLie) {
  // A 10x8 data window at (5, 3) of a WxH display window, against a full image with the same
  // values there and 0 elsewhere (what OpenEXR says lies outside a data window).
  std::vector<float> full(size_t(W) * H * 3, 0.0f), window(size_t(10) * 8 * 3);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 10; ++x)
      for (int c = 0; c < 3; ++c) {
        const float v = 0.1f * float(x) + 0.01f * float(y) + float(c);
        window[(size_t(y) * 10 + size_t(x)) * 3 + size_t(c)] = v;
        full[(size_t(y + 3) * W + size_t(x + 5)) * 3 + size_t(c)] = v;
      }
  OIIO::ImageSpec spec(10, 8, 3, OIIO::TypeDesc::FLOAT);
  spec.x = 5;
  spec.y = 3;
  spec.full_x = 0;
  spec.full_y = 0;
  spec.full_width = W;
  spec.full_height = H;
  const auto windowed = test::temp_dir("verdict") / "windowed.exr";
  auto out = OIIO::ImageOutput::create(windowed.string());
  ASSERT_TRUE(out && out->open(windowed.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, window.data()));
  out->close();
  CompareOptions o;
  o.max_abs = 0.0;
  const CompareReport r = compare_images(windowed, write_rgb("window_full", full, ".exr"), o);
  EXPECT_EQ(r.width, W);
  EXPECT_EQ(r.height, H);
  EXPECT_TRUE(r.passed()) << r.summary();
}

TEST(CompareVerdict, PercentilesAreNearestRank) {
  // 1200 pixels: errors 0 except 24 pixels (2 %) of error 0.5 and one of 1.0 in G.
  std::vector<float> ref(size_t(W) * H * 3, 0.5f), test = ref;
  for (int k = 0; k < 24; ++k)
    test[size_t(k) * 3 + 1] += 0.5f;
  test[size_t(500) * 3 + 1] += 1.0f;
  const CompareReport r =
      compare_images(write_rgb("pct_test", test, ".exr"), write_rgb("pct_ref", ref, ".exr"), CompareOptions{});
  const ErrorStats &g = r.channels[1];
  EXPECT_EQ(g.p50, 0.0);
  EXPECT_EQ(g.p90, 0.0);
  EXPECT_EQ(g.p99, 0.5);  // rank 1188 of 1200: the 1175 zeros end at 1175
  EXPECT_EQ(g.p999, 0.5); // rank 1199 of 1200: the 24 values of 0.5 end at 1199
  EXPECT_EQ(g.max_abs, 1.0);
  EXPECT_EQ(r.pixel_error.p99, 0.5);
}

TEST(CompareVerdict, HeatmapScalesToP99AndGreysWhatWasNotCompared) {
  RefImage ref = dense_object();
  RefImage test = ref;
  for (int x = 10; x < 30; ++x)
    test.rgba[(size_t(12) * W + size_t(x)) * 4] += 0.1f; // a row of error 0.1
  test.rgba[(size_t(15) * W + 15) * 4] += 10.0f;         // one hot pixel
  const auto r = ref.write("heat_ref"), t = test.write("heat_test");
  const CompareReport report = compare_images(t, r, CompareOptions{});
  const auto png = test::temp_dir("verdict") / "heat.png";
  write_heatmap(png, report, HeatmapScale::P99);
  OIIO::ImageBuf buf(png.string());
  float sky[3], row[3], hot[3];
  buf.getpixel(0, 0, sky, 3);
  buf.getpixel(20, 12, row, 3);
  buf.getpixel(15, 15, hot, 3);
  EXPECT_NEAR(sky[0], 0.5f, 1.0f / 255.0f); // background, not counted: grey
  // The row's 0.1 is the 99th percentile (20 of 432 pixels are >= 0.1), so it is the top of the
  // scale (viridis yellow), as is the clamped hot pixel.
  EXPECT_NEAR(row[0], 0.993f, 2.0f / 255.0f);
  EXPECT_NEAR(hot[0], 0.993f, 2.0f / 255.0f);
  const auto linear_png = test::temp_dir("verdict") / "heat_linear.png"; // a new name: OIIO caches files
  write_heatmap(linear_png, report, HeatmapScale::Linear);
  OIIO::ImageBuf linear(linear_png.string());
  linear.getpixel(20, 12, row, 3);
  EXPECT_LT(row[0], 0.3f); // 0.1 of 10: near the dark end
  // The EXR heat map is the error itself, one float channel, value for value.
  const auto exr = test::temp_dir("verdict") / "heat.exr";
  write_heatmap(exr, report, HeatmapScale::P99);
  OIIO::ImageBuf error(exr.string());
  ASSERT_EQ(error.spec().nchannels, 1);
  EXPECT_EQ(error.spec().channel_name(0), "error");
  std::vector<float> values(size_t(report.width) * size_t(report.height));
  ASSERT_TRUE(error.get_pixels(error.roi(), OIIO::TypeDesc::FLOAT, values.data()));
  EXPECT_EQ(values, report.error);
}

TEST(CompareVerdict, BadInputIsOneClearLine) {
  const RefImage ref = dense_object();
  const auto r = ref.write("bad_ref");
  // A truncated TEST.
  const auto truncated = test::temp_dir("verdict") / "truncated.exr";
  std::filesystem::copy_file(r, truncated, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(truncated, std::filesystem::file_size(truncated) / 2);
  int status = -1;
  std::string out = run(truncated.string() + " " + r.string() + " --max-abs 0", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("truncated.exr"), std::string::npos) << out;
  // A missing TEST, a size mismatch.
  out = run("/nonexistent/t.exr " + r.string() + " --max-abs 0", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("/nonexistent/t.exr: does not exist"), std::string::npos) << out;
  std::vector<float> small(size_t(W) * H * 3, 0.0f);
  OIIO::ImageSpec spec(W - 1, H, 3, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf buf(spec);
  const auto other = test::temp_dir("verdict") / "other_size.exr";
  ASSERT_TRUE(buf.write(other.string()));
  out = run(other.string() + " " + r.string() + " --max-abs 0", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("39x30"), std::string::npos) << out;
  // A mask needing ids REF lacks.
  const auto plain = write_rgb("no_ids", small, ".exr");
  out = run(plain.string() + " " + plain.string() + " --max-abs 0 --ignore-edges", &status);
  EXPECT_EQ(status, 2) << out;
  EXPECT_NE(out.find("id.inst"), std::string::npos) << out;
  out = run(plain.string() + " " + plain.string() + " --max-abs 0 --ignore-edges=prims", &status);
  EXPECT_EQ(status, 2) << out;
  out = run(plain.string() + " " + plain.string() + " --max-abs 0 --min-compared 50", &status);
  EXPECT_EQ(status, 2) << out;
}

} // namespace
} // namespace dsr
