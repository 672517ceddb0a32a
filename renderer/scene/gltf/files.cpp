#include "scene/gltf/files.h"

#include <tiny_gltf.h>

#include <png.h>
#include <turbojpeg.h>

#include <memory>

#include "core/errors.h"
#include "scene/gltf/common.h"

namespace showroom::scene::gltf {

namespace {

bool fs_exists(const std::string& path, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  try {
    return ctx->bundle->files.count(Bundle::resolve_uri(path)) > 0;
  } catch (const RenderError& p) {
    ctx->refusal = p.what();
    return false;
  }
}
std::string fs_expand(const std::string& path, void*) { return path; }
bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  try {
    auto it = ctx->bundle->files.find(Bundle::resolve_uri(path));
    if (it == ctx->bundle->files.end()) {
      ctx->refusal = "uri " + quote(path) + " names a file that is not in the bundle";
      if (err) *err = ctx->refusal;
      return false;
    }
    *out = it->second;
    return true;
  } catch (const RenderError& p) {
    ctx->refusal = p.what();
    if (err) *err = p.what();
    return false;
  }
}
bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "showroomd never writes files for a scene";
  return false;
}

// Decodes PNG (libpng's simplified API) and JPEG (libjpeg-turbo) from memory to RGBA8, the size
// read from the header and checked against the limit and the budget first. glTF images hold
// straight (unassociated) alpha, which 8-bit RGBA from libpng is; grey is spread over RGB, a
// missing alpha is 255, 16 bits are rounded to 8. Neither library's text quotes the file's bytes.
class TextureDecoder {
 public:
  virtual ~TextureDecoder() = default;
  // The size from the header; false with `why` set when it cannot be read.
  virtual bool header(int& width, int& height, int& channels, std::string& why) = 0;
  virtual bool decode(uint8_t* rgba, std::string& why) = 0;
};

// libpng prefixes a chunk's error with the chunk's name, four bytes of the file: only its own text is kept.
std::string libpng_text(const char* message) {
  std::string m(message);
  size_t colon = m.rfind(": ");
  return colon == std::string::npos ? m : m.substr(colon + 2);
}

class PngDecoder : public TextureDecoder {
 public:
  PngDecoder(const unsigned char* bytes, int size) : bytes_(bytes), size_(size) { image_.version = PNG_IMAGE_VERSION; }
  ~PngDecoder() override { png_image_free(&image_); }
  bool header(int& width, int& height, int& channels, std::string& why) override {
    if (!png_image_begin_read_from_memory(&image_, bytes_, size_t(size_))) return why = libpng_text(image_.message), false;
    width = int(std::min<png_uint_32>(image_.width, 1u << 30)), height = int(std::min<png_uint_32>(image_.height, 1u << 30));
    channels = int(PNG_IMAGE_SAMPLE_CHANNELS(image_.format));
    return true;
  }
  bool decode(uint8_t* rgba, std::string& why) override {
    image_.format = PNG_FORMAT_RGBA;
    if (!png_image_finish_read(&image_, nullptr, rgba, 0, nullptr)) return why = libpng_text(image_.message), false;
    return true;
  }

 private:
  const unsigned char* bytes_;
  int size_;
  png_image image_{};
};

class JpegDecoder : public TextureDecoder {
 public:
  JpegDecoder(const unsigned char* bytes, int size) : bytes_(bytes), size_(size), handle_(tjInitDecompress()) {}
  ~JpegDecoder() override {
    if (handle_) tjDestroy(handle_);
  }
  bool header(int& width, int& height, int& channels, std::string& why) override {
    int subsampling = 0, colorspace = 0;
    if (!handle_ || tjDecompressHeader3(handle_, bytes_, static_cast<unsigned long>(size_), &width, &height, &subsampling, &colorspace) != 0)
      return why = handle_ ? tjGetErrorStr2(handle_) : "no decompressor", false;
    width_ = width, height_ = height;
    channels = colorspace == TJCS_GRAY ? 1 : colorspace == TJCS_CMYK || colorspace == TJCS_YCCK ? 4 : 3;
    return true;
  }
  bool decode(uint8_t* rgba, std::string& why) override {
    if (tjDecompress2(handle_, bytes_, static_cast<unsigned long>(size_), rgba, width_, 0, height_, TJPF_RGBA, TJFLAG_ACCURATEDCT) != 0)
      return why = tjGetErrorStr2(handle_), false;
    return true;
  }

 private:
  const unsigned char* bytes_;
  int size_;
  tjhandle handle_;
  int width_ = 0, height_ = 0;
};

bool load_image(tinygltf::Image* image, const int image_idx, std::string* err, std::string*, int, int,
                const unsigned char* bytes, int size, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  std::string who = idx("images", image_idx);
  auto fail = [&](const std::string& m) {
    if (err) *err += who + ": " + m + "\n";
    ctx->refusal = who + ": " + m;
    return false;
  };
  if (size < 8) return fail("image data is empty or truncated");
  std::unique_ptr<TextureDecoder> decoder;
  const char* ext = nullptr;
  if (bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' && bytes[3] == 'G') ext = "png", decoder = std::make_unique<PngDecoder>(bytes, size);
  else if (bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) ext = "jpg", decoder = std::make_unique<JpegDecoder>(bytes, size);
  if (!ext) return fail("not a PNG or JPEG image (mimeType " + quote(image->mimeType) + "); showroomd decodes PNG and JPEG");
  int width = 0, height = 0, channels = 0;
  std::string why;
  if (!decoder->header(width, height, channels, why)) return fail(std::string("cannot decode the ") + ext + " data: " + why);
  int max = ctx->limits->max_texture_size;
  if (width <= 0 || height <= 0 || channels <= 0)
    return fail("image has no pixels");
  if (width > max || height > max)
    return fail("image is " + std::to_string(width) + "x" + std::to_string(height) +
                ", larger than the texture limit " + std::to_string(max) + " (--max-texture-size)");
  int nc = std::min(channels, 4);
  // The decoded channels, their RGBA8 copy, and on upload a staging copy and the mip chain (4/3).
  uint64_t px = uint64_t(width) * uint64_t(height);
  try {
    ctx->budget->charge(px * uint64_t(nc + 4 + 4) + px * 16 / 3,
                        who + " (" + std::to_string(width) + "x" + std::to_string(height) + ", decoded)");
  } catch (const RenderError& p) {
    ctx->budget_refusal = p.what();
    return fail(p.what());
  }
  image->image.resize(size_t(px) * 4);
  if (!decoder->decode(image->image.data(), why)) return fail("cannot decode the pixels: " + why);
  image->width = width;
  image->height = height;
  image->component = 4;
  image->bits = 8;
  image->pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
  return true;
}

}  // namespace

void install_callbacks(tinygltf::TinyGLTF& loader, LoadContext& ctx) {
  tinygltf::FsCallbacks fs{};
  fs.FileExists = &fs_exists;
  fs.ExpandFilePath = &fs_expand;
  fs.ReadWholeFile = &fs_read;
  fs.WriteWholeFile = &fs_write;
  fs.user_data = &ctx;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(&load_image, &ctx);
}

}  // namespace showroom::scene::gltf
