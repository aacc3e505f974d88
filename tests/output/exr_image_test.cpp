// dsr's EXR chunk encoder against OpenEXR's reader and writer: every compression it encodes reads
// back bit for bit through OpenEXR, at sizes that leave partial chunks, with channels of each
// type given in any order, incompressible lines stored raw, long names and both attribute types.
#include <cstring>
#include <random>

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>

#include "dsr/error.hpp"
#include "output/exr_image.hpp"
#include "test_util.hpp"

namespace dsr {
namespace {

// 37 x 35: two zip chunks of 16 lines and a partial one of 3; odd width and line sizes.
constexpr int W = 37, H = 35;
constexpr size_t N = size_t(W) * H;

struct Planes {
  std::vector<float> smooth, noise;
  std::vector<uint32_t> ids;
  std::vector<Imath::half> halves;
};

// A smooth ramp (compresses), random bits (does not: its chunks are stored raw), ids with a sky
// of 0xFFFFFFFF, and half values.
Planes make_planes() {
  Planes p;
  std::mt19937 rng(7);
  for (size_t i = 0; i < N; ++i) {
    const int x = int(i % W), y = int(i / W);
    p.smooth.push_back(y < 4 ? 0.0f : 0.01f * float(x) + 0.5f * float(y));
    const uint32_t bits = rng(); // any bits, NaNs too: a float channel is stored as bits
    float f;
    std::memcpy(&f, &bits, 4);
    p.noise.push_back(f);
    p.ids.push_back(x < 5 ? 0xFFFFFFFFu : uint32_t(x * 1000 + y));
    p.halves.push_back(Imath::half(float(x - y) / 8.0f));
  }
  return p;
}

ExrImage image_of(const Planes &p) {
  const std::string long_name = "a.channel.name.longer.than.thirty.one.bytes";
  ExrImage image{W, H, {}, {}};
  // Not sorted by name: the writer sorts them.
  image.channels = {{"noise", ExrPixel::Float, p.noise.data()},
                    {"Z", ExrPixel::Float, p.smooth.data()},
                    {"id.prim", ExrPixel::Uint, p.ids.data()},
                    {"R", ExrPixel::Half, p.halves.data()},
                    {long_name, ExrPixel::Float, p.smooth.data()}};
  glm::mat4 m(1.0f);
  m[3] = glm::vec4(1, 2, 3, 1); // a translation, m[column][row]
  image.attributes = {{"dsr:note", std::string("a string")}, {"worldToCamera", m}};
  return image;
}

template <typename T> std::vector<T> read(Imf::InputFile &in, const char *name, Imf::PixelType type) {
  std::vector<T> values(N);
  Imf::FrameBuffer fb;
  fb.insert(name, Imf::Slice(type, reinterpret_cast<char *>(values.data()), sizeof(T), sizeof(T) * W));
  in.setFrameBuffer(fb);
  in.readPixels(0, H - 1);
  return values;
}

template <typename T> bool same_bits(const std::vector<T> &a, const std::vector<T> &b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(ExrImage, EveryEncodingReadsBackBitForBitThroughOpenExr) {
  const Planes p = make_planes();
  const ExrImage image = image_of(p);
  const auto dir = test::temp_dir("exr_image");
  const std::pair<ExrCompression, Imf::Compression> encodings[] = {
      {ExrCompression::None, Imf::NO_COMPRESSION},
      {ExrCompression::Zips, Imf::ZIPS_COMPRESSION},
      {ExrCompression::Zip, Imf::ZIP_COMPRESSION},
      {ExrCompression::Piz, Imf::PIZ_COMPRESSION}, // OpenEXR's writer: the same description
  };
  for (const auto &[compression, imf] : encodings) {
    for (int level : {1, 2, 9}) {
      if (!(compression == ExrCompression::Zip || compression == ExrCompression::Zips) && level != 1) continue;
      SCOPED_TRACE(std::to_string(int(compression)) + " level " + std::to_string(level));
      const auto file = dir / ("c" + std::to_string(int(compression)) + "_" + std::to_string(level) + ".exr");
      write_exr_image(file, image, {compression, level, 2});
      Imf::InputFile in(file.c_str());
      EXPECT_EQ(in.header().compression(), imf);
      const auto window = in.header().dataWindow();
      EXPECT_EQ(window.max.x - window.min.x + 1, W);
      EXPECT_EQ(window.max.y - window.min.y + 1, H);
      std::vector<std::string> names;
      for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it)
        names.push_back(it.name());
      EXPECT_EQ(names, (std::vector<std::string>{"R", "Z", "a.channel.name.longer.than.thirty.one.bytes", "id.prim",
                                                 "noise"}));
      EXPECT_TRUE(same_bits(read<float>(in, "Z", Imf::FLOAT), p.smooth));
      EXPECT_TRUE(same_bits(read<float>(in, "a.channel.name.longer.than.thirty.one.bytes", Imf::FLOAT), p.smooth));
      EXPECT_TRUE(same_bits(read<float>(in, "noise", Imf::FLOAT), p.noise));
      EXPECT_TRUE(same_bits(read<uint32_t>(in, "id.prim", Imf::UINT), p.ids));
      EXPECT_TRUE(same_bits(read<Imath::half>(in, "R", Imf::HALF), p.halves));
      EXPECT_EQ(in.header().typedAttribute<Imf::StringAttribute>("dsr:note").value(), "a string");
      const Imath::M44f m = in.header().typedAttribute<Imf::M44fAttribute>("worldToCamera").value();
      EXPECT_EQ(m.translation(), Imath::V3f(1, 2, 3)); // row vectors: the translation in the last row
    }
  }
}

// Deflating makes the smooth image smaller than its bytes; the noise alone is stored raw, so a
// zip file of it is no larger than the raw lines and their chunk table.
TEST(ExrImage, ZipCompressesAndStoresIncompressibleChunksRaw) {
  const Planes p = make_planes();
  const auto dir = test::temp_dir("exr_image_raw");
  const ExrImage smooth{W, H, {{"Z", ExrPixel::Float, p.smooth.data()}}, {}};
  const ExrImage noise{W, H, {{"Z", ExrPixel::Float, p.noise.data()}}, {}};
  for (const ExrCompression c : {ExrCompression::None, ExrCompression::Zip})
    for (const auto &[name, image] : {std::pair{"smooth", &smooth}, std::pair{"noise", &noise}})
      write_exr_image(dir / (std::string(name) + std::to_string(int(c)) + ".exr"), *image, {c, 2, 1});
  const auto size = [&](const char *name, ExrCompression c) {
    return std::filesystem::file_size(dir / (std::string(name) + std::to_string(int(c)) + ".exr"));
  };
  EXPECT_LT(size("smooth", ExrCompression::Zip) * 2, size("smooth", ExrCompression::None));
  // The same raw lines in 3 chunks instead of 35: 32 fewer (8-byte offset + 8-byte chunk header)s,
  // and the header's compression attribute differs in value only.
  EXPECT_EQ(size("noise", ExrCompression::Zip) + 32 * 16, size("noise", ExrCompression::None));
  Imf::InputFile in((dir / ("noise" + std::to_string(int(ExrCompression::Zip)) + ".exr")).c_str());
  EXPECT_TRUE(same_bits(read<float>(in, "Z", Imf::FLOAT), p.noise));
}

// What OpenEXR cannot store is an error naming the file, with either writer, and leaves no file
// behind: a name over 255 bytes (which OpenEXR's C++ writer would cut short), and an attribute
// of a standard name with another type (which the core library reports, holding its lock).
TEST(ExrImage, WhatOpenExrCannotStoreIsAnErrorNamingTheFile) {
  const Planes p = make_planes();
  const auto dir = test::temp_dir("exr_image_bad");
  const ExrImage long_name{W, H, {{std::string(256, 'n'), ExrPixel::Float, p.smooth.data()}}, {}};
  const ExrImage wrong_type{W, H, {{"Z", ExrPixel::Float, p.smooth.data()}}, {{"channels", std::string("text")}}};
  for (const ExrCompression c : {ExrCompression::Zip, ExrCompression::Piz}) {
    for (const auto &[image, expected] :
         {std::pair{&long_name, "has 256 bytes (OpenEXR stores 1 to 255)"}, std::pair{&wrong_type, ""}}) {
      const auto file = dir / ("bad" + std::to_string(int(c)) + ".exr");
      try {
        write_exr_image(file, *image, {c, 2, 2});
        ADD_FAILURE() << "written: " << int(c) << " " << expected;
      } catch (const Error &e) {
        const std::string what = e.what();
        EXPECT_NE(what.find(file.string() + ": cannot write EXR: "), std::string::npos) << what;
        EXPECT_NE(what.find(expected), std::string::npos) << what;
      }
      EXPECT_TRUE(std::filesystem::is_empty(dir)) << int(c) << " " << expected;
    }
  }
}

// The bytes of a file depend on the image and its encoding, not on how many threads encode it.
TEST(ExrImage, TheBytesDoNotDependOnTheThreadCount) {
  const Planes p = make_planes();
  const ExrImage image = image_of(p);
  const auto dir = test::temp_dir("exr_image_threads");
  for (const ExrCompression c : {ExrCompression::Zips, ExrCompression::Zip}) {
    write_exr_image(dir / "one.exr", image, {c, 2, 1});
    write_exr_image(dir / "three.exr", image, {c, 2, 3});
    EXPECT_EQ(test::slurp(dir / "one.exr"), test::slurp(dir / "three.exr")) << int(c);
  }
}

} // namespace
} // namespace dsr
