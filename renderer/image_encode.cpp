#include "image_encode.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <libdeflate.h>
#include <turbojpeg.h>
#include <webp/encode.h>

#include "exr_memory.h"

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace showroom {

namespace {

void put_u32(std::vector<uint8_t>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(uint8_t(v >> s));
}

// One PNG chunk: length, type, data, and the CRC-32 of type and data (PNG spec, 5.3).
void put_chunk(std::vector<uint8_t>& out, const char type[4], const uint8_t* data, size_t n) {
  put_u32(out, uint32_t(n));
  size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put_u32(out, libdeflate_crc32(0, out.data() + at, n + 4));
}

struct CompressorFree {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

}  // namespace

std::vector<uint8_t> encode_png(const uint8_t* rgba, uint32_t w, uint32_t h, int level) {
  // A compressor per thread and level: allocating one costs more than small frames take to compress.
  thread_local std::unique_ptr<libdeflate_compressor, CompressorFree> compressor;
  thread_local int compressor_level = -1;
  if (!compressor || compressor_level != level) {
    compressor.reset(libdeflate_alloc_compressor(level));
    compressor_level = level;
    if (!compressor) throw std::runtime_error("libdeflate: no compressor at level " + std::to_string(level));
  }
  // Scanlines with filter type 0 (none) each: the filters cost more time than they save bytes here.
  // The scratch buffers stay with the thread: fresh multi-megabyte allocations page-fault on
  // every touch, and that cost 4 times the compression itself (bench --only encode).
  thread_local std::vector<uint8_t> raw, idat;
  size_t stride = size_t(w) * 4;
  raw.resize((stride + 1) * h);
  for (uint32_t y = 0; y < h; ++y) {
    raw[y * (stride + 1)] = 0;
    std::memcpy(&raw[y * (stride + 1) + 1], rgba + y * stride, stride);
  }
  idat.resize(libdeflate_zlib_compress_bound(compressor.get(), raw.size()));
  size_t n = libdeflate_zlib_compress(compressor.get(), raw.data(), raw.size(), idat.data(), idat.size());
  if (n == 0) throw std::runtime_error("libdeflate: the frame did not compress");
  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.reserve(n + 128);
  std::vector<uint8_t> ihdr;
  put_u32(ihdr, w);
  put_u32(ihdr, h);
  ihdr.insert(ihdr.end(), {8, 6, 0, 0, 0});  // 8 bits, RGBA, deflate, adaptive filtering, no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  const uint8_t intent = 0;  // sRGB, perceptual: the pixels are sRGB-encoded display values
  put_chunk(out, "sRGB", &intent, 1);
  put_chunk(out, "IDAT", idat.data(), n);
  put_chunk(out, "IEND", nullptr, 0);
  if (raw.capacity() > (size_t(32) << 20)) {  // a frame beyond ~2800x2800: not kept for the next
    std::vector<uint8_t>().swap(raw);
    std::vector<uint8_t>().swap(idat);
  }
  return out;
}

std::vector<uint8_t> encode_jpeg(const uint8_t* rgba, uint32_t w, uint32_t h, int quality) {
  struct HandleFree {
    void operator()(void* t) const { tjDestroy(t); }
  };
  thread_local std::unique_ptr<void, HandleFree> handle(tjInitCompress());
  if (!handle) throw std::runtime_error("libjpeg-turbo: no compressor");
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  if (tjCompress2(handle.get(), rgba, int(w), int(w) * 4, int(h), TJPF_RGBA, &buf, &size, TJSAMP_420, quality, 0) != 0) {
    std::string why = tjGetErrorStr2(handle.get());
    tjFree(buf);
    throw std::runtime_error("libjpeg-turbo: " + why);
  }
  std::vector<uint8_t> out(buf, buf + size);
  tjFree(buf);
  return out;
}

std::vector<uint8_t> encode_webp(const uint8_t* rgba, uint32_t w, uint32_t h, int quality, bool lossless) {
  WebPConfig config;
  if (!WebPConfigInit(&config)) throw std::runtime_error("libwebp: version mismatch");
  if (lossless) {
    WebPConfigLosslessPreset(&config, 0);  // the fastest lossless preset
    config.exact = 1;                      // lossless means every pixel, colour under alpha 0 too
  } else {
    config.quality = float(quality);
    config.method = 0;
  }
  WebPPicture pic;
  if (!WebPPictureInit(&pic)) throw std::runtime_error("libwebp: version mismatch");
  pic.width = int(w);
  pic.height = int(h);
  pic.use_argb = lossless ? 1 : 0;
  WebPMemoryWriter writer;
  WebPMemoryWriterInit(&writer);
  pic.writer = WebPMemoryWrite;
  pic.custom_ptr = &writer;
  // Alpha is kept; the encoder drops an alpha plane that is opaque everywhere.
  bool ok = WebPPictureImportRGBA(&pic, rgba, int(w) * 4) && WebPEncode(&config, &pic);
  int error = pic.error_code;
  WebPPictureFree(&pic);
  std::vector<uint8_t> out(writer.mem, writer.mem + (ok ? writer.size : 0));
  WebPMemoryWriterClear(&writer);
  if (!ok) throw std::runtime_error("libwebp: encoding failed (error " + std::to_string(error) + ")");
  return out;
}

std::vector<uint8_t> encode_image(const RenderResult& r, const EncodeSettings& s) {
  switch (r.format) {
    case ImageFormat::png: return encode_png(r.rgba8.data(), r.width, r.height);
    case ImageFormat::jpeg: return encode_jpeg(r.rgba8.data(), r.width, r.height, s.jpeg_quality);
    case ImageFormat::webp: return encode_webp(r.rgba8.data(), r.width, r.height, s.webp_quality, s.webp_lossless);
    case ImageFormat::exr: break;
  }
  // EXR: every layer's channels side by side in one image; OpenEXR keeps the dotted names as
  // layers (N.X, N.Y, N.Z is layer N).
  std::vector<std::string> names;
  for (auto& l : r.layers) names.insert(names.end(), l.channels.begin(), l.channels.end());
  int channels = int(names.size());
  if (channels == 0) throw std::runtime_error("an EXR needs at least one output layer");
  size_t n = size_t(r.width) * r.height;
  std::vector<float> interleaved(n * channels);
  size_t at = 0;
  for (auto& l : r.layers) {
    size_t c = l.channels.size();
    for (size_t i = 0; i < n; ++i)
      for (size_t k = 0; k < c; ++k) interleaved[i * channels + at + k] = l.data[i * c + k];
    at += c;
  }
  // OpenEXR itself (not OpenImageIO, whose 260 libraries cost every process ~300 ms of dynamic
  // linking at start: issue 40's cold start). It lists channels by name, so the file keeps the
  // same order whoever wrote it; no capDate or other clock, so a frame is the same bytes twice
  // (showroom-batch's goldens compare bytes across runs).
  std::vector<uint8_t> out;
  try {
    Imf::Header header(int(r.width), int(r.height));
    header.compression() = Imf::ZIP_COMPRESSION;
    Imf::FrameBuffer frame;
    const size_t pixel = sizeof(float) * size_t(channels);
    for (int i = 0; i < channels; ++i) {
      header.channels().insert(names[i], Imf::Channel(Imf::FLOAT));
      frame.insert(names[i], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(interleaved.data() + i), pixel, pixel * r.width));
    }
    ExrMemoryOut stream(out);
    Imf::OutputFile file(stream, header);
    file.setFrameBuffer(frame);
    file.writePixels(int(r.height));
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("EXR encoding failed: ") + e.what());
  }
  return out;
}

}  // namespace showroom
