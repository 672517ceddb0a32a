#include "environment/environment.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfMultiPartInputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <stb/stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <span>
#include <sstream>

#include "core/errors.h"
#include "exr_memory.h"

namespace showroom::environment {

namespace {
constexpr float kPi = 3.14159265358979f;

RenderError bad_environment(const std::string& detail) { return {ErrorKind::invalid_scene, "invalid-environment", detail}; }

float smooth_box(float x, float half_width, float edge) {
  // 1 inside, 0 outside, a smoothstep of width `edge` between: a soft box's falloff.
  float t = std::clamp((half_width + edge - std::abs(x)) / (2.0f * edge), 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}
}  // namespace

glm::vec3 equirect_direction(float u, float v) {
  float phi = (u - 0.5f) * 2.0f * kPi, theta = v * kPi;
  return {std::sin(theta) * std::sin(phi), std::cos(theta), -std::sin(theta) * std::cos(phi)};
}

glm::vec2 equirect_uv(glm::vec3 d) {
  d = glm::normalize(d);
  return {0.5f + std::atan2(d.x, -d.z) / (2.0f * kPi), std::acos(std::clamp(d.y, -1.0f, 1.0f)) / kPi};
}

std::string invalid_reason(const EnvironmentImage& image) {
  if (image.width < 2 || image.height < 1 || image.width > kMaxWidth || image.height > kMaxHeight)
    return "an environment is from 2x1 to " + std::to_string(kMaxWidth) + "x" + std::to_string(kMaxHeight) + " texels; this one is " +
           std::to_string(image.width) + "x" + std::to_string(image.height);
  if (image.rgb.size() != size_t(image.width) * image.height * 3) return "the texel data does not match the size";
  // Refused, not clamped: a NaN or a negative radiance is a broken file, and a silently changed
  // environment would light the scene wrongly without anyone noticing.
  size_t bad = 0, first = 0;
  for (size_t i = 0; i < image.rgb.size(); ++i)
    if (!std::isfinite(image.rgb[i]) || image.rgb[i] < 0.0f || image.rgb[i] > kMaxRadiance) {
      if (!bad) first = i;
      ++bad;
    }
  if (!bad) return "";
  size_t texel = first / 3;
  float v = image.rgb[first];
  std::ostringstream s;
  s << bad << " texel value" << (bad == 1 ? " is" : "s are") << " negative, not finite or over " << kMaxRadiance
    << "; the first at x=" << texel % image.width << ", y=" << texel / image.width << ", channel " << "RGB"[first % 3] << " ("
    << (std::isnan(v) ? "NaN" : std::isinf(v) ? (v > 0 ? "+Inf" : "-Inf") : v < 0 ? "negative" : "too bright") << ")";
  return s.str();
}

namespace {
// Radiance's resolution line: the standard "-Y h +X w" is scanlines from the top, each from the
// left; "+Y" starts at the bottom, "-X" at the right, and an X first ("+X w -Y h") stores column
// after column. stb_image reads only the standard line, so the file is handed to it with its line
// rewritten to "-Y scanlines +X texels" (the texels in file order), and the layout applied here.
struct RadianceLayout {
  bool x_major = false;         // the file's scanlines are columns
  bool major_reversed = false;  // scanlines from the bottom (Y) or from the right (X)
  bool minor_reversed = false;  // texels along a scanline from the right (X) or from the bottom (Y)
  long scanlines = 0, texels = 0;  // as the file stores them
  size_t line_begin = 0, line_end = 0;  // the resolution line's bytes, its newline excluded
};
std::optional<RadianceLayout> radiance_layout(std::span<const uint8_t> bytes) {
  std::string_view text(reinterpret_cast<const char*>(bytes.data()), std::min<size_t>(bytes.size(), 64 * 1024));
  size_t end = text.find("\n\n");
  if (end == std::string_view::npos) return std::nullopt;
  size_t eol = text.find('\n', end + 2);
  if (eol == std::string_view::npos) return std::nullopt;
  std::string line(text.substr(end + 2, eol - (end + 2)));
  char s1 = 0, a1 = 0, s2 = 0, a2 = 0;
  long n1 = 0, n2 = 0;
  if (std::sscanf(line.c_str(), " %c%c %ld %c%c %ld", &s1, &a1, &n1, &s2, &a2, &n2) != 6) return std::nullopt;
  if (!((a1 == 'Y' && a2 == 'X') || (a1 == 'X' && a2 == 'Y')) || (s1 != '+' && s1 != '-') || (s2 != '+' && s2 != '-'))
    return std::nullopt;
  RadianceLayout l;
  l.x_major = a1 == 'X';
  // Shown with +Y up and +X right: the top row first, the left column first.
  l.major_reversed = l.x_major ? s1 == '-' : s1 == '+';
  l.minor_reversed = l.x_major ? s2 == '+' : s2 == '-';
  l.scanlines = n1;
  l.texels = n2;
  l.line_begin = end + 2;
  l.line_end = eol;
  return l;
}

void check_size(int64_t w, int64_t h, bool volume = false) {
  const std::string size = std::to_string(w) + "x" + std::to_string(h);
  if (w < 2 || h < 1 || volume)
    throw bad_environment("the image is too small or its size is invalid (" + size + (volume ? ", a volume" : "") +
                          "); an environment is from 2x1 to " + std::to_string(kMaxWidth) + "x" + std::to_string(kMaxHeight) + " texels");
  if (w > int64_t(kMaxWidth) || h > int64_t(kMaxHeight))
    throw too_large("an environment is at most " + std::to_string(kMaxWidth) + "x" + std::to_string(kMaxHeight) +
                    " texels; this one is " + size);
}

// Whether the texel data after the resolution line holds every scanline: stb_image reads zeros
// past the end, so a truncated file would pass for a darker one. Run-length scanlines (2, 2, then
// the length; widths 8 to 32767) are walked run by run, each channel to the width; otherwise the
// file is flat, 4 bytes a texel.
bool radiance_complete(std::span<const uint8_t> data, long scanlines, long texels) {
  const uint64_t flat = uint64_t(scanlines) * uint64_t(texels) * 4;
  const bool rle = texels >= 8 && texels < 32768 && data.size() >= 4 && data[0] == 2 && data[1] == 2 && !(data[2] & 0x80);
  if (!rle) return data.size() >= flat;
  size_t p = 0;
  for (long s = 0; s < scanlines; ++s) {
    if (p + 4 > data.size() || data[p] != 2 || data[p + 1] != 2 || ((long(data[p + 2]) << 8) | data[p + 3]) != texels) return false;
    p += 4;
    for (int channel = 0; channel < 4; ++channel)
      for (long count = 0; count < texels;) {
        if (p >= data.size()) return false;
        const uint8_t c = data[p++];
        const long run = c > 128 ? c - 128 : c;
        if (run == 0 || count + run > texels) return false;
        p += c > 128 ? 1 : size_t(run);
        if (p > data.size()) return false;
        count += run;
      }
  }
  return true;
}

// Radiance HDR through stb_image (Debian's libstb, which tinygltf links already): RGB texels in
// the file's order, a row per scanline.
std::vector<float> read_radiance(std::span<const uint8_t> bytes, RadianceLayout& layout) {
  std::optional<RadianceLayout> l = radiance_layout(bytes);
  if (!l) throw bad_environment("the hdr image cannot be read: its header has no resolution line like -Y 512 +X 1024");
  layout = *l;
  check_size(layout.x_major ? layout.scanlines : layout.texels, layout.x_major ? layout.texels : layout.scanlines);
  if (!radiance_complete(bytes.subspan(layout.line_end + 1), layout.scanlines, layout.texels))
    throw bad_environment("the hdr image's texels cannot be decoded: the file is truncated or damaged");
  std::vector<uint8_t> standard(bytes.begin(), bytes.begin() + long(layout.line_begin));
  const std::string line = "-Y " + std::to_string(layout.scanlines) + " +X " + std::to_string(layout.texels);
  standard.insert(standard.end(), line.begin(), line.end());
  standard.insert(standard.end(), bytes.begin() + long(layout.line_end), bytes.end());
  int w = 0, h = 0, n = 0;
  float* texels = stbi_loadf_from_memory(standard.data(), int(standard.size()), &w, &h, &n, 3);
  if (!texels || w != layout.texels || h != layout.scanlines) {
    stbi_image_free(texels);
    throw bad_environment("the hdr image's texels cannot be decoded: the file is truncated or damaged");
  }
  std::vector<float> out(texels, texels + size_t(w) * size_t(h) * 3);
  stbi_image_free(texels);
  return out;
}

// OpenEXR through OpenEXR itself: flat scanline or tiled, its R, G and B channels (half, float or
// uint) as float, top row first. Deep images are refused for what they are.
std::vector<float> read_openexr(std::span<const uint8_t> bytes, int64_t& w, int64_t& h) {
  try {
    ExrMemoryIn header_stream(bytes);
    Imf::MultiPartInputFile parts(header_stream);
    const Imf::Header& header = parts.header(0);
    if (header.hasType() && Imf::isDeepData(header.type()))
      throw bad_environment("the OpenEXR image is deep (a list of samples per pixel); an environment is a flat image: one RGB "
                            "value per texel, scanline or tiled");
  } catch (const RenderError&) {
    throw;
  } catch (const std::exception&) {
    throw bad_environment("the exr image cannot be read: its header is damaged or truncated");
  }
  std::vector<float> rgb;
  try {
    ExrMemoryIn stream(bytes);
    Imf::InputFile file(stream);
    const Imath::Box2i window = file.header().dataWindow();
    w = int64_t(window.max.x) - window.min.x + 1;
    h = int64_t(window.max.y) - window.min.y + 1;
    check_size(w, h);
    int channels = 0;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) ++channels;
    for (const char* c : {"R", "G", "B"})
      if (!file.header().channels().findChannel(c))
        throw bad_environment("an environment needs R, G and B channels; this image has " + std::to_string(channels) +
                              (channels ? " without " + std::string(c) : ""));
    rgb.resize(size_t(w) * size_t(h) * 3);
    // The slices' base is where texel (0, 0) of the data window's coordinates would be.
    char* base = reinterpret_cast<char*>(rgb.data()) - (int64_t(window.min.x) + int64_t(window.min.y) * w) * int64_t(3 * sizeof(float));
    Imf::FrameBuffer frame;
    for (int c = 0; c < 3; ++c)
      frame.insert(c == 0 ? "R" : c == 1 ? "G" : "B",
                   Imf::Slice(Imf::FLOAT, base + c * sizeof(float), 3 * sizeof(float), size_t(w) * 3 * sizeof(float)));
    file.setFrameBuffer(frame);
    file.readPixels(window.min.y, window.max.y);
  } catch (const RenderError&) {
    throw;
  } catch (const std::exception&) {
    throw bad_environment("the exr image's texels cannot be decoded: the file is truncated or damaged");
  }
  return rgb;
}
}  // namespace

EnvironmentImage decode(std::span<const uint8_t> bytes) {
  // The format from the magic bytes: Radiance starts "#?", OpenEXR with 0x762f3101.
  const bool hdr = bytes.size() >= 2 && bytes[0] == '#' && bytes[1] == '?';
  const bool exr = bytes.size() >= 4 && bytes[0] == 0x76 && bytes[1] == 0x2f && bytes[2] == 0x31 && bytes[3] == 0x01;
  if (!hdr && !exr) throw bad_environment("not a Radiance HDR (#?...) or OpenEXR image");
  // What the file is, from its header, before any texel is decoded (each reader checks the size).
  RadianceLayout layout;
  int64_t stored_w = 0, stored_h = 0;
  std::vector<float> stored;
  if (hdr) {
    stored = read_radiance(bytes, layout);
    stored_w = layout.texels, stored_h = layout.scanlines;
  } else {
    stored = read_openexr(bytes, stored_w, stored_h);
  }
  const int64_t w = layout.x_major ? stored_h : stored_w, h = layout.x_major ? stored_w : stored_h;
  EnvironmentImage out;
  out.width = uint32_t(w);
  out.height = uint32_t(h);
  out.rgb.resize(stored.size());
  for (int64_t s = 0; s < stored_h; ++s)      // the file's scanlines
    for (int64_t p = 0; p < stored_w; ++p) {  // and the texels along each
      int64_t major = layout.major_reversed ? stored_h - 1 - s : s, minor = layout.minor_reversed ? stored_w - 1 - p : p;
      int64_t x = layout.x_major ? major : minor, y = layout.x_major ? minor : major;
      std::copy_n(&stored[size_t(s * stored_w + p) * 3], 3, &out.rgb[size_t(y * w + x) * 3]);
    }
  if (std::string why = invalid_reason(out); !why.empty()) throw bad_environment(why);
  return out;
}

EnvironmentImage downsampled(EnvironmentImage image, uint32_t max_width) {
  while (image.width > max_width) {
    // An odd last column or row is averaged with itself: nothing is skipped.
    EnvironmentImage half;
    half.width = (image.width + 1) / 2;
    half.height = std::max(1u, (image.height + 1) / 2);
    half.rgb.resize(size_t(half.width) * half.height * 3);
    for (uint32_t y = 0; y < half.height; ++y)
      for (uint32_t x = 0; x < half.width; ++x) {
        uint32_t x0 = 2 * x, y0 = std::min(2 * y, image.height - 1);
        uint32_t x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
        glm::vec3 s = image.texel(x0, y0) + image.texel(x1, y0) + image.texel(x0, y1) + image.texel(x1, y1);
        float* o = &half.rgb[(size_t(y) * half.width + x) * 3];
        o[0] = 0.25f * s.r, o[1] = 0.25f * s.g, o[2] = 0.25f * s.b;
      }
    image = std::move(half);
  }
  return image;
}

EnvironmentImage studio(uint32_t width) {
  EnvironmentImage img;
  img.width = width;
  img.height = width / 2;
  img.rgb.resize(size_t(img.width) * img.height * 3);
  // The gradient matches the backdrop the studio had before environments (0.07 below, 0.32
  // above, slightly blue); the boxes are what polished surfaces reflect.
  const glm::vec3 top(0.32f, 0.34f, 0.37f), bottom(0.07f, 0.07f, 0.08f);
  struct Box {
    glm::vec3 centre, right, up;  // unit axes; half sizes along right and up
    float half_right, half_up;
    glm::vec3 radiance;
  };
  auto box = [](glm::vec3 c, glm::vec3 up_hint, float hr, float hu, glm::vec3 radiance) {
    c = glm::normalize(c);
    glm::vec3 r = glm::normalize(glm::cross(up_hint, c));
    return Box{c, r, glm::cross(c, r), hr, hu, radiance};
  };
  const Box boxes[] = {
      box({0.0f, 1.0f, 0.05f}, {0, 0, -1}, 0.45f, 0.3f, glm::vec3(4.0f)),               // overhead
      box({-1.0f, 0.35f, 0.25f}, {0, 1, 0}, 0.12f, 0.45f, glm::vec3(3.0f, 2.9f, 2.8f)),  // strip, left
      box({1.0f, 0.3f, 0.35f}, {0, 1, 0}, 0.12f, 0.45f, glm::vec3(2.6f, 2.7f, 3.0f)),    // strip, right
      box({0.2f, 0.45f, -1.0f}, {0, 1, 0}, 0.3f, 0.18f, glm::vec3(2.0f)),               // behind
  };
  for (uint32_t y = 0; y < img.height; ++y)
    for (uint32_t x = 0; x < img.width; ++x) {
      glm::vec3 d = equirect_direction((x + 0.5f) / img.width, (y + 0.5f) / img.height);
      glm::vec3 c = glm::mix(bottom, top, std::clamp(d.y * 0.5f + 0.5f, 0.0f, 1.0f));
      for (const Box& b : boxes) {
        float facing = glm::dot(d, b.centre);
        if (facing <= 0.0f) continue;
        glm::vec3 p = d / facing;  // on the plane through the box's centre, facing the origin
        c += b.radiance * smooth_box(glm::dot(p, b.right), b.half_right, 0.06f) * smooth_box(glm::dot(p, b.up), b.half_up, 0.06f);
      }
      float* o = &img.rgb[(size_t(y) * img.width + x) * 3];
      o[0] = c.r, o[1] = c.g, o[2] = c.b;
    }
  return img;
}

EnvironmentImage uniform(glm::vec3 radiance, uint32_t width) {
  EnvironmentImage img;
  img.width = width;
  img.height = std::max(1u, width / 2);
  img.rgb.resize(size_t(img.width) * img.height * 3);
  for (size_t i = 0; i < img.rgb.size(); i += 3) img.rgb[i] = radiance.r, img.rgb[i + 1] = radiance.g, img.rgb[i + 2] = radiance.b;
  return img;
}

namespace {
// The real spherical harmonics of bands 0 to 2 at unit direction d.
std::array<float, 9> sh_basis(glm::vec3 d) {
  return {0.282095f,
          0.488603f * d.y,
          0.488603f * d.z,
          0.488603f * d.x,
          1.092548f * d.x * d.y,
          1.092548f * d.y * d.z,
          0.315392f * (3.0f * d.z * d.z - 1.0f),
          1.092548f * d.x * d.z,
          0.546274f * (d.x * d.x - d.y * d.y)};
}
}  // namespace

Lighting compute_lighting(const EnvironmentImage& image) {
  Lighting out;
  std::array<glm::dvec3, 9> sh{};
  glm::dvec3 sky(0.0), ground(0.0), mean(0.0);
  double sky_w = 0, ground_w = 0, total_w = 0;
  for (uint32_t y = 0; y < image.height; ++y) {
    float v = (y + 0.5f) / image.height;
    // The texel's solid angle: (2pi / w) (pi / h) sin(theta).
    double w = (2.0 * kPi / image.width) * (kPi / image.height) * std::sin(v * kPi);
    for (uint32_t x = 0; x < image.width; ++x) {
      glm::vec3 d = equirect_direction((x + 0.5f) / image.width, v);
      glm::dvec3 L(image.texel(x, y));
      out.max_radiance = std::max({out.max_radiance, float(L.r), float(L.g), float(L.b)});
      auto b = sh_basis(d);
      for (int k = 0; k < 9; ++k) sh[k] += L * (w * b[k]);
      mean += L * w, total_w += w;
      if (d.y >= 0) sky += L * w, sky_w += w;
      if (d.y <= 0) ground += L * w, ground_w += w;
    }
  }
  // The cosine lobe's convolution per band (pi, 2pi/3, pi/4), then / pi: what the lighting adds
  // as diffuse before albedo.
  const double band[9] = {1.0, 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.25, 0.25, 0.25, 0.25, 0.25};
  for (int k = 0; k < 9; ++k) out.sh[k] = glm::vec3(sh[k] * band[k]);
  out.sky = glm::vec3(sky / std::max(sky_w, 1e-30));
  out.ground = glm::vec3(ground / std::max(ground_w, 1e-30));
  out.mean = glm::vec3(mean / std::max(total_w, 1e-30));
  return out;
}

glm::vec3 sh_irradiance(const std::array<glm::vec3, 9>& sh, glm::vec3 n) {
  auto b = sh_basis(glm::normalize(n));
  glm::vec3 e(0.0f);
  for (int k = 0; k < 9; ++k) e += sh[k] * b[k];
  return glm::max(e, glm::vec3(0.0f));
}

}  // namespace showroom::environment
