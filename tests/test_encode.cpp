// The display encoders (renderer/image_encode.cpp), decoded again by OpenImageIO (libpng,
// libjpeg) and libwebp's decoder: PNG and lossless WebP give back every byte, alpha included; JPEG and lossy
// WebP stay close (PSNR) and lossy WebP keeps alpha; odd sizes and a 1x1 image work.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <webp/decode.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <unistd.h>

#include "image_encode.h"

using namespace showroom;

namespace {

// A frame-like test card: smooth gradients, a hard-edged disc and an alpha ramp with holes.
std::vector<uint8_t> card(uint32_t w, uint32_t h) {
  std::vector<uint8_t> px(size_t(w) * h * 4);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      uint8_t* p = &px[(size_t(y) * w + x) * 4];
      float u = (x + 0.5f) / w, v = (y + 0.5f) / h;
      bool disc = (u - 0.5f) * (u - 0.5f) + (v - 0.5f) * (v - 0.5f) < 0.08f;
      p[0] = uint8_t(disc ? 230 : 255 * u);
      p[1] = uint8_t(disc ? 40 : 255 * v);
      p[2] = uint8_t(disc ? 20 : 128 + 100 * std::sin(6 * u));
      p[3] = uint8_t(x % 7 == 3 ? 0 : 255 * (0.25f + 0.75f * v));
    }
  return px;
}

struct Decoded {
  int w = 0, h = 0, channels = 0;
  std::vector<uint8_t> px;
};

Decoded decode(const std::vector<uint8_t>& bytes, const char* name) {
  if (std::string(name).ends_with(".webp")) {  // libwebp's own decoder: OpenImageIO premultiplies WebP alpha
    Decoded d;
    uint8_t* px = WebPDecodeRGBA(bytes.data(), bytes.size(), &d.w, &d.h);
    if (!px) {
      ADD_FAILURE() << "libwebp cannot decode it";
      return {};
    }
    d.channels = 4;
    d.px.assign(px, px + size_t(d.w) * d.h * 4);
    WebPFree(px);
    return d;
  }
  // Through a file: OpenImageIO 2.4 drops an IOProxy that comes with a config.
  std::string path = ::testing::TempDir() + "/showroom_encode_" + std::to_string(getpid()) + "_" + name;
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // the pixels as stored, not premultiplied
  auto in = OIIO::ImageInput::open(path, &config);
  std::remove(path.c_str());
  if (!in) {
    ADD_FAILURE() << name << ": " << OIIO::geterror();
    return {};
  }
  Decoded d{in->spec().width, in->spec().height, in->spec().nchannels, {}};
  d.px.resize(size_t(d.w) * d.h * d.channels);
  if (!in->read_image(0, 0, 0, d.channels, OIIO::TypeDesc::UINT8, d.px.data())) return {};
  return d;
}

// PSNR of the colour channels (dB) between RGBA pixels and a decoded image of 3 or 4 channels.
double psnr(const std::vector<uint8_t>& rgba, const Decoded& d) {
  double se = 0;
  size_t n = size_t(d.w) * d.h;
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      double e = double(rgba[i * 4 + c]) - d.px[i * d.channels + c];
      se += e * e;
    }
  double mse = se / (3.0 * n);
  return mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

}  // namespace

TEST(Encode, PngGivesBackEveryByte) {
  for (auto [w, h] : {std::pair<uint32_t, uint32_t>{97, 61}, {1, 1}, {256, 3}}) {
    auto px = card(w, h);
    for (int level : {1, 4, 12}) {
      auto png = encode_png(px.data(), w, h, level);
      ASSERT_EQ(std::memcmp(png.data(), "\x89PNG\r\n\x1a\n", 8), 0);
      Decoded d = decode(png, "frame.png");  // libpng checks every chunk's CRC and the zlib stream
      ASSERT_EQ(d.w, int(w)) << OIIO::geterror();
      ASSERT_EQ(d.channels, 4);
      EXPECT_TRUE(d.px == px) << w << "x" << h << " level " << level;
    }
  }
}

TEST(Encode, JpegIsCloseAndHasNoAlpha) {
  auto px = card(160, 96);
  auto jpeg = encode_jpeg(px.data(), 160, 96, 90);
  Decoded d = decode(jpeg, "frame.jpg");
  ASSERT_EQ(d.w, 160);
  EXPECT_EQ(d.channels, 3);
  EXPECT_GT(psnr(px, d), 30.0);
  EXPECT_GT(encode_jpeg(px.data(), 160, 96, 95).size(), encode_jpeg(px.data(), 160, 96, 40).size()) << "quality is honoured";
}

TEST(Encode, WebpLossyKeepsAlphaAndLosslessIsExact) {
  auto px = card(97, 61);
  auto lossy = encode_webp(px.data(), 97, 61, 85, false);
  ASSERT_EQ(std::memcmp(lossy.data(), "RIFF", 4), 0);
  ASSERT_EQ(std::memcmp(lossy.data() + 8, "WEBP", 4), 0);
  Decoded d = decode(lossy, "frame.webp");
  ASSERT_EQ(d.w, 97) << OIIO::geterror();
  ASSERT_EQ(d.channels, 4);
  int worst_alpha = 0;
  for (size_t i = 0; i < size_t(97) * 61; ++i) worst_alpha = std::max(worst_alpha, std::abs(int(px[i * 4 + 3]) - d.px[i * 4 + 3]));
  EXPECT_LE(worst_alpha, 1) << "the alpha plane is compressed losslessly";
  // Colour is compared where it is visible: lossy WebP may change it under alpha 0.
  std::vector<uint8_t> opaque = px;
  for (size_t i = 0; i < opaque.size(); i += 4) opaque[i + 3] = 255;
  Decoded o = decode(encode_webp(opaque.data(), 97, 61, 85, false), "frame.webp");
  EXPECT_GT(psnr(opaque, o), 28.0);
  Decoded exact = decode(encode_webp(px.data(), 97, 61, 85, true), "frame.webp");
  ASSERT_EQ(exact.channels, 4);
  EXPECT_TRUE(exact.px == px) << "lossless: every byte, colour under alpha 0 too";
  Decoded one = decode(encode_webp(px.data(), 1, 1, 85, false), "frame.webp");
  EXPECT_EQ(one.w, 1);
}
