#include "scene/gltf/files.h"

#include <tiny_gltf.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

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

// Decodes PNG and JPEG with OpenImageIO from memory, checking the size limit first.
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
  const char* ext = nullptr;
  if (bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' && bytes[3] == 'G') ext = "png";
  else if (bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) ext = "jpg";
  if (!ext) return fail("not a PNG or JPEG image (mimeType " + quote(image->mimeType) + "); showroomd decodes PNG and JPEG");
  OIIO::Filesystem::IOMemReader reader(bytes, size_t(size));
  // glTF images hold straight (unassociated) alpha, and OpenImageIO premultiplies PNG alpha on
  // read unless told not to: texels of alpha 128 came out at half their colour. The proxy goes in
  // the config too: OpenImageIO 2.4's open(name, config, proxy) drops it.
  OIIO::Filesystem::IOProxy* proxy = &reader;
  OIIO::ImageSpec config, opened;
  config.attribute("oiio:UnassociatedAlpha", 1);
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
  std::string name = std::string("texture.") + ext;
  auto in = OIIO::ImageInput::create(name, false, &config, proxy);
  if (!in || !in->open(name, opened, config))
    return fail(std::string("cannot decode the ") + ext + " data: " + (in ? in->geterror() : OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  int max = ctx->limits->max_texture_size;
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    return fail("image has no pixels");
  if (spec.width > max || spec.height > max)
    return fail("image is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                ", larger than the texture limit " + std::to_string(max) + " (--max-texture-size)");
  int nc = std::min(spec.nchannels, 4);
  // The decoded channels, their RGBA8 copy, and on upload a staging copy and the mip chain (4/3).
  uint64_t px = uint64_t(spec.width) * uint64_t(spec.height);
  try {
    ctx->budget->charge(px * uint64_t(nc + 4 + 4) + px * 16 / 3,
                        who + " (" + std::to_string(spec.width) + "x" + std::to_string(spec.height) + ", decoded)");
  } catch (const RenderError& p) {
    ctx->budget_refusal = p.what();
    return fail(p.what());
  }
  std::vector<uint8_t> src(size_t(spec.width) * spec.height * nc);
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::UINT8, src.data()))
    return fail("cannot decode the pixels: " + in->geterror());
  size_t n = size_t(spec.width) * spec.height;
  image->image.resize(n * 4);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* s = &src[i * nc];
    uint8_t* d = &image->image[i * 4];
    if (nc == 1) d[0] = d[1] = d[2] = s[0], d[3] = 255;
    else if (nc == 2) d[0] = d[1] = d[2] = s[0], d[3] = s[1];
    else d[0] = s[0], d[1] = s[1], d[2] = s[2], d[3] = nc == 4 ? s[3] : 255;
  }
  image->width = spec.width;
  image->height = spec.height;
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
