#include "image_encode.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace showroom {

std::vector<uint8_t> encode_image(const RenderResult& r, int jpeg_quality) {
  std::vector<unsigned char> out;
  OIIO::Filesystem::IOVecOutput writer(out);
  const char* name = r.format == ImageFormat::png ? "frame.png" : r.format == ImageFormat::jpeg ? "frame.jpg" : "frame.exr";
  auto o = OIIO::ImageOutput::create(name);
  if (!o) throw std::runtime_error(std::string("OpenImageIO has no writer for ") + name + ": " + OIIO::geterror());
  bool exr = r.format == ImageFormat::exr;
  int channels = r.format == ImageFormat::jpeg ? 3 : 4;
  // EXR: every layer's channels side by side in one image; OpenEXR keeps the dotted names as
  // layers (N.X, N.Y, N.Z is layer N).
  std::vector<float> interleaved;
  std::vector<std::string> names;
  if (exr) {
    for (auto& l : r.layers) names.insert(names.end(), l.channels.begin(), l.channels.end());
    channels = int(names.size());
    if (channels == 0) throw std::runtime_error("an EXR needs at least one output layer");
    size_t n = size_t(r.width) * r.height;
    interleaved.resize(n * channels);
    size_t at = 0;
    for (auto& l : r.layers) {
      size_t c = l.channels.size();
      for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < c; ++k) interleaved[i * channels + at + k] = l.data[i * c + k];
      at += c;
    }
  }
  OIIO::ImageSpec spec(int(r.width), int(r.height), channels, exr ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  if (exr) {
    spec.channelnames = names;
    spec.alpha_channel = -1;
    for (int i = 0; i < channels; ++i)
      if (names[i] == "A") spec.alpha_channel = i;
    spec.z_channel = -1;
    for (int i = 0; i < channels; ++i)
      if (names[i] == "Z") spec.z_channel = i;
  }
  if (r.format == ImageFormat::jpeg) spec.attribute("Compression", "jpeg:" + std::to_string(jpeg_quality));
  if (exr) {
    spec.attribute("compression", "zip");
    // Without a DateTime of its own, the EXR writer stamps the clock into capDate: the same frame
    // would not be the same bytes twice (showroom-batch's goldens compare bytes across runs).
    spec.attribute("DateTime", "");
  } else {
    spec.attribute("oiio:ColorSpace", "sRGB");
  }
  if (!o->supports("ioproxy") || !o->set_ioproxy(&writer))
    throw std::runtime_error(std::string("OpenImageIO cannot write ") + name + " to memory");
  if (!o->open(name, spec)) throw std::runtime_error("cannot start encoding: " + o->geterror());
  bool ok;
  if (exr) {
    ok = o->write_image(OIIO::TypeDesc::FLOAT, interleaved.data());
  } else if (channels == 3) {
    // Drop alpha: 4-byte pixels, 3 channels written.
    ok = o->write_image(OIIO::TypeDesc::UINT8, r.rgba8.data(), 4);
  } else {
    ok = o->write_image(OIIO::TypeDesc::UINT8, r.rgba8.data());
  }
  if (!ok || !o->close()) throw std::runtime_error("encoding failed: " + o->geterror());
  return std::vector<uint8_t>(out.begin(), out.end());
}

}  // namespace showroom
