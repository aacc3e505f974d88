#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>

#include "dsr/compare.hpp"
#include "dsr/error.hpp"
#include "image_io/image_io.hpp"
#include "output/atomic_file.hpp"

namespace dsr {

void write_heatmap(const std::filesystem::path &file, const CompareReport &report, HeatmapScale scale) {
  const std::string ext = file.extension().string();
  if (ext == ".exr") { // the error itself, one float channel; OpenEXR reports every write error itself
    write_atomically(file, [&](const std::filesystem::path &tmp) {
      try {
        Imf::Header header(report.width, report.height);
        header.channels().insert("error", Imf::Channel(Imf::FLOAT));
        Imf::FrameBuffer frame;
        frame.insert("error",
                     Imf::Slice(Imf::FLOAT, const_cast<char *>(reinterpret_cast<const char *>(report.error.data())),
                                sizeof(float), sizeof(float) * size_t(report.width)));
        Imf::OutputFile out(tmp.c_str(), header);
        out.setFrameBuffer(frame);
        out.writePixels(report.height);
      } catch (const std::exception &e) {
        throw Error(file.string(), std::string("cannot write the heat map: ") + e.what());
      }
    });
    return;
  }
  if (ext != ".png") throw Error(file.string(), "a heat map is .png or .exr");
  const std::vector<unsigned char> png =
      image_io("writing the heat map " + file.string()).encode_heatmap_png(report, scale, file.string());
  write_atomically(file, [&](const std::filesystem::path &tmp) {
    write_file_bytes(tmp, std::string_view(reinterpret_cast<const char *>(png.data()), png.size()), file);
  });
}

} // namespace dsr
