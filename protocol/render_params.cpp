// RenderParams: a request's parameters, from a query (through the option table) and back, and
// as the renderer's FrameSettings.
#include "render_params.h"

#include <algorithm>
#include <cmath>

#include "options.h"
#include "problem.h"
#include "query_decode.h"

namespace showroom::protocol {

const char* content_type(ImageFormat f) {
  switch (f) {
    case ImageFormat::png: return "image/png";
    case ImageFormat::jpeg: return "image/jpeg";
    case ImageFormat::exr: return "image/x-exr";
    case ImageFormat::webp: return "image/webp";
  }
  return "application/octet-stream";
}


RenderParams RenderParams::from_query(const std::map<std::string, std::string>& q, const Limits& limits, bool stream) {
  for (auto& [k, v] : q) {
    const OptionSpec* o = find_option(k);
    if (!o) throw bad_request("unknown parameter " + quote(k) + "; known: " + option_names());
    if (o->stream_only && !stream)
      throw bad_request("parameter " + quote(k) + " is a /v1/stream setting; a single render sends one frame");
  }
  RenderParams p;
  for (auto& o : render_options())  // each option in table order; the checks across options follow
    if (auto it = q.find(o.name); it != q.end()) o.apply(p, it->second, limits);
  auto get = [&](const char* k) -> const std::string* {
    auto it = q.find(k);
    return it == q.end() ? nullptr : &it->second;
  };
  if (!p.color_only()) {
    // Float data is EXR; unless told otherwise, a non-colour request gets EXR.
    if (!get("format")) p.format = ImageFormat::exr;
    else if (p.format != ImageFormat::exr)
      throw bad_request("output=" + printable(*get("output")) + " is float data and only comes as format=exr; " +
                        to_string(p.format) + " carries colour alone");
  }
  if (p.format == ImageFormat::webp && (p.width > kMaxWebpSide || p.height > kMaxWebpSide))
    throw bad_request("format=webp is at most " + std::to_string(kMaxWebpSide) + " pixels a side (the WebP format's limit); " +
                      std::to_string(p.width) + "x" + std::to_string(p.height) + " asked");
  if (p.camera && (p.eye || p.target))
    throw bad_request("give either 'camera' (a glTF camera index) or 'eye'/'target', not both");
  if (p.eye && p.target && *p.eye == *p.target)
    throw bad_request("'eye' and 'target' are the same point; the view direction is undefined");
  if (p.up) {
    auto& u = *p.up;
    if (u[0] == 0 && u[1] == 0 && u[2] == 0) throw bad_request("'up' must not be the zero vector");
  }
  return p;
}

FrameSettings RenderParams::frame_settings() const {
  FrameSettings f;
  f.width = uint32_t(width);
  f.height = uint32_t(height);
  f.view = {camera, eye, target, up, yfov_degrees, fit_sphere};
  f.outputs = outputs;
  f.color = format == ImageFormat::exr ? ColorEncoding::linear_hdr : ColorEncoding::display;
  f.format = format;
  f.tonemap = tonemap;
  f.stage = stage;
  f.lights = lights;
  f.environment = environment;
  f.exposure = exposure;
  f.floor_roughness = floor_roughness;
  f.floor_color = floor_color;
  f.backdrop_color = backdrop_color;
  f.variant = variant;
  f.materials.assign(materials.begin(), materials.end());
  f.quality = quality;
  f.effects = effects;
  f.budget_ms = budget_ms;
  f.render_scale = render_scale;
  f.accumulate = accumulate;
  f.resume = resume;
  return f;
}

std::map<std::string, std::string> RenderParams::to_query() const {
  std::map<std::string, std::string> q;
  for (auto& o : render_options())
    if (auto v = o.value(*this)) q[o.name] = *v;
  return q;
}

nlohmann::json RenderParams::to_json() const {
  nlohmann::json j;
  for (auto& [k, v] : to_query()) j[k] = v;
  return j;
}

}  // namespace showroom::protocol
