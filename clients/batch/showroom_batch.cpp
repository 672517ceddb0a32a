// showroom-batch: renders the jobs of a manifest (clients/batch/manifest.h) in this process (no
// daemon: the container case) or through a running showroomd (--server), writes the images,
// report.json and junit.xml, and with --golden compares each image with the golden of the same name.
//   showroom-batch MANIFEST --out DIR [--golden DIR [--update-golden]] [--threshold-rmse R]
//                  [--threshold-ssim S] [--allow-outside] [--device NAME] [--validation]
//                  [--server http://HOST:PORT [--token TOKEN]]
// Exit: 0 all rendered (and matched), 1 an image differs beyond its threshold (or has no golden),
// 2 a job could not render or the manifest was refused (before anything rendered).
#include <unistd.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <stb/stb_image.h>
#include <boost/asio/error.hpp>
#include <boost/beast/http/error.hpp>
#include <boost/system/system_error.hpp>
#include <webp/decode.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include "core/image_metrics.h"
#include "exr_memory.h"
#include "http_client.h"
#include "image_encode.h"
#include "manifest.h"
#include "problem.h"
#include "renderer.h"
#include "scene/bundle.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"
#include "stream_messages.h"
#include "text.h"

using namespace showroom;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::vector<uint8_t> read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

constexpr uintmax_t kMaxSceneFileBytes = uintmax_t(2) << 30;

// A file a .gltf names, beside it: symlinks resolved, it must stay in `folder` (the manifest's,
// unless --allow-outside) and be a regular file of a sane size.
fs::path scene_part(const fs::path& gltf, const std::string& key, const fs::path& folder, bool allow_outside) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(gltf.parent_path() / key, ec);
  if (ec) throw std::runtime_error(key + ": " + ec.message());
  if (!allow_outside && !batch::inside(p, folder)) throw std::runtime_error(key + " is outside the manifest's folder");
  if (!fs::is_regular_file(p, ec)) throw std::runtime_error("no file " + p.string() + " (named by a uri)");
  if (fs::file_size(p, ec) > kMaxSceneFileBytes) throw std::runtime_error(key + " is larger than 2 GiB");
  return p;
}

// A scene as the manifest names it: imported here (checked before anything renders) and, for
// --server, the body POST /v1/scenes takes (empty for the daemon's embedded default scene).
struct LoadedScene {
  scene::Scene scene;
  std::string content_type, body;
};

// A scene file: a .glb, a .zip bundle, or a .gltf with the files its uris name (beside it).
LoadedScene import_scene(const std::string& file, const RenderLimits& limits, const fs::path& folder, bool allow_outside) {
  if (file == batch::kBuiltinDefault) return {scene::default_scene(), "", ""};
  fs::path path(file);
  std::vector<uint8_t> bytes = read_file(path);
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  if (ext == ".zip") {
    MemoryBudget budget(uint64_t(4) << 30);
    scene::Scene sc = scene::import_bundle(scene::read_zip(bytes, uint64_t(4) << 30, budget), limits);
    return {std::move(sc), "application/zip", std::string(bytes.begin(), bytes.end())};
  }
  if (ext == ".glb") return {scene::import_gltf(bytes, scene::Bundle{}, limits), "model/gltf-binary", std::string(bytes.begin(), bytes.end())};
  // .gltf: the buffers and images it names, by uri relative to it (the bundle refuses "..").
  json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
  scene::Bundle bundle;
  bundle.add(path.filename().string(), bytes);
  if (j.is_object())
    for (const char* list : {"buffers", "images"})
      if (j.contains(list) && j[list].is_array())
        for (auto& item : j[list])
          if (item.is_object() && item.contains("uri") && item["uri"].is_string()) {
            std::string uri = item["uri"];
            if (uri.rfind("data:", 0) == 0) continue;
            std::string key = scene::Bundle::resolve_uri(uri);
            if (!bundle.files.count(key)) bundle.add(key, read_file(scene_part(path, key, folder, allow_outside)));
          }
  client::MultipartBody body = client::multipart_body(bundle.files);
  return {scene::import_bundle(bundle, limits), std::move(body.content_type), std::move(body.body)};
}

// A setting's JSON value as the query text of the option of the same name.
std::string query_text(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number()) return v.dump();
  std::string s;
  if (v.is_array()) {
    for (auto& x : v) s += (s.empty() ? "" : ",") + query_text(x);
  } else if (v.is_object()) {
    for (auto& [k, x] : v.items()) s += (s.empty() ? "" : ",") + k + ":" + query_text(x);
  }
  return s;
}

// A job's render parameters: its settings through the option table's parsers, then its camera
// and material as the stream messages of the same names (validated against the scene).
protocol::RenderParams job_params(const batch::ManifestJob& job, const scene::Scene& sc, const protocol::Limits& limits) {
  std::map<std::string, std::string> q;
  json camera, material;
  for (auto& [k, v] : job.settings.items()) {
    if (k == "camera") camera = v;
    else if (k == "material") material = v;
    else q[k] = query_text(v);
  }
  protocol::RenderParams p = protocol::RenderParams::from_query(q, limits);
  if (!p.variant.empty() && sc.variant_index(p.variant) < 0) {
    std::string known;
    for (auto& n : sc.variants) known += (known.empty() ? "" : ", ") + n;
    throw protocol::bad_request("variant: the scene has no variant " + protocol::quote(p.variant) + "; it has: " +
                                (known.empty() ? "none" : known));
  }
  protocol::StreamScene ss = protocol::stream_scene_of(job.scene, sc);
  auto message = [&](const char* key, const json& value) {
    try {
      p = protocol::parse_stream_message(json{{"seq", 1}, {key, value}}.dump(), 0, p, ss, limits, p.format).params;
    } catch (const protocol::StreamMessageError& e) {
      throw protocol::bad_request(std::string(key) + ": " + e.what());
    }
  };
  if (camera.is_number_integer()) camera = json{{"index", camera}};  // a glTF camera, as the query's camera=N
  if (camera.is_object()) {  // the stream's parser ignores what it does not read: a typo is refused here
    bool orbit = camera.contains("orbit"), index = camera.contains("index");
    for (auto& [k, v] : camera.items()) {
      bool known = index ? k == "index" : orbit ? (k == "orbit" || k == "yfov") : (k == "eye" || k == "target" || k == "up" || k == "yfov");
      if (!known)
        throw protocol::bad_request("camera." + k + ": unknown key; a camera is {\"index\": N}, {eye, target, up, yfov} or "
                                    "{orbit: {yaw, pitch, distance}, yfov}");
    }
    if (orbit && camera["orbit"].is_object())
      for (auto& [k, v] : camera["orbit"].items())
        if (k != "yaw" && k != "pitch" && k != "distance") throw protocol::bad_request("camera.orbit." + k + ": unknown key");
  }
  if (camera.is_object() && camera.contains("index")) {
    if (camera.size() != 1 || !camera["index"].is_number_integer() || camera["index"].get<int64_t>() < 0 ||
        camera["index"].get<int64_t>() >= int64_t(sc.cameras.size()))
      throw protocol::bad_request("camera: {\"index\": N} names one of the scene's " + std::to_string(sc.cameras.size()) +
                                  " glTF cameras, alone");
    p.camera = camera["index"].get<int>();
  } else if (!camera.is_null()) {
    message("camera", camera);
  }
  if (!material.is_null()) message("material", material);
  return p;
}

const char* extension(protocol::ImageFormat f) {
  switch (f) {
    case protocol::ImageFormat::png: return ".png";
    case protocol::ImageFormat::jpeg: return ".jpeg";
    case protocol::ImageFormat::exr: return ".exr";
    case protocol::ImageFormat::webp: return ".webp";
  }
  return ".bin";
}

struct Pixels {
  int width = 0, height = 0, channels = 0;
  std::vector<std::string> names;
  std::vector<float> data;  // linear: 8-bit colour decoded from sRGB (alpha as it is)
  std::vector<float> luma;  // for SSIM: 8-bit images as encoded, float ones clamped to [0, 1]
};

float srgb_to_linear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

// What the daemon writes (PNG, JPEG, WebP, EXR), read with the libraries it writes them with
// (OpenEXR, libwebp) and stb_image: no OpenImageIO, whose 260 libraries the container would carry.
Pixels read_pixels(const fs::path& file) {
  std::ifstream f(file, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + file.string());
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Pixels p;
  bool encoded = true;  // integer pixels: sRGB colour
  if (bytes.size() >= 4 && bytes[0] == 0x76 && bytes[1] == 0x2f && bytes[2] == 0x31 && bytes[3] == 0x01) {
    encoded = false;
    try {
      ExrMemoryIn stream(bytes);
      Imf::InputFile in(stream);
      const Imath::Box2i window = in.header().dataWindow();
      p.width = window.max.x - window.min.x + 1;
      p.height = window.max.y - window.min.y + 1;
      for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) p.names.push_back(it.name());
      p.channels = int(p.names.size());
      p.data.resize(size_t(p.width) * p.height * p.channels);
      const size_t pixel = sizeof(float) * size_t(p.channels), row = pixel * size_t(p.width);
      char* base = reinterpret_cast<char*>(p.data.data()) - int64_t(window.min.x) * int64_t(pixel) - int64_t(window.min.y) * int64_t(row);
      Imf::FrameBuffer frame;
      for (int c = 0; c < p.channels; ++c) frame.insert(p.names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), pixel, row));
      in.setFrameBuffer(frame);
      in.readPixels(window.min.y, window.max.y);
    } catch (const std::exception& e) {
      throw std::runtime_error("cannot decode " + file.string() + ": " + e.what());
    }
  } else {
    uint8_t* decoded = nullptr;
    int w = 0, h = 0, n = 0;
    const bool webp = bytes.size() >= 12 && std::memcmp(bytes.data(), "RIFF", 4) == 0 && std::memcmp(bytes.data() + 8, "WEBP", 4) == 0;
    if (webp) decoded = WebPDecodeRGBA(bytes.data(), bytes.size(), &w, &h), n = 4;
    else decoded = stbi_load_from_memory(bytes.data(), int(bytes.size()), &w, &h, &n, 0);
    if (!decoded) throw std::runtime_error("cannot decode " + file.string() + (webp ? "" : std::string(": ") + stbi_failure_reason()));
    p.width = w, p.height = h, p.channels = n;
    p.names = n == 1 ? std::vector<std::string>{"Y"} : n == 2 ? std::vector<std::string>{"Y", "A"}
              : n == 3 ? std::vector<std::string>{"R", "G", "B"} : std::vector<std::string>{"R", "G", "B", "A"};
    p.data.resize(size_t(w) * h * n);
    for (size_t i = 0; i < p.data.size(); ++i) p.data[i] = decoded[i] / 255.0f;
    if (webp) WebPFree(decoded);
    else stbi_image_free(decoded);
  }
  size_t n = size_t(p.width) * p.height;
  p.luma.resize(n);
  for (size_t i = 0; i < n; ++i) {
    float* px = &p.data[i * p.channels];
    float y = p.channels >= 3 ? 0.2126f * px[0] + 0.7152f * px[1] + 0.0722f * px[2] : px[0];
    p.luma[i] = encoded ? y : std::clamp(std::isfinite(y) ? y : 0.0f, 0.0f, 1.0f);
    if (encoded)
      for (int c = 0; c < std::min(p.channels, 3); ++c) px[c] = srgb_to_linear(px[c]);
  }
  return p;
}

struct Comparison {
  bool same_size = false;
  double rmse = 0, ssim = 1;
  std::vector<float> heat;  // the largest |a - b| of a pixel's channels
};

Comparison compare(const Pixels& a, const Pixels& b) {
  Comparison c;
  c.same_size = a.width == b.width && a.height == b.height && a.channels == b.channels && a.names == b.names;
  if (!c.same_size) return c;
  size_t n = size_t(a.width) * a.height;
  double se = 0;
  c.heat.assign(n, 0.0f);
  for (size_t i = 0; i < a.data.size(); ++i) {
    double d = double(a.data[i]) - b.data[i];
    if (!std::isfinite(d)) d = 1.0;  // a NaN or Inf in either counts as a full difference
    se += d * d;
    c.heat[i / a.channels] = std::max(c.heat[i / a.channels], float(std::abs(d)));
  }
  c.rmse = std::sqrt(se / double(std::max<size_t>(a.data.size(), 1)));
  std::vector<float> unused;
  c.ssim = compare_images(a.luma, b.luma, std::vector<bool>(n, true), uint32_t(a.width), uint32_t(a.height), &unused).ssim;
  return c;
}

// The heat map of a difference: black (none) through red to yellow and white (>= 0.25).
void write_heat_map(const fs::path& file, const std::vector<float>& heat, int w, int h) {
  std::vector<uint8_t> rgb(size_t(w) * h * 3);
  for (size_t i = 0; i < heat.size(); ++i) {
    float t = std::clamp(heat[i] / 0.25f, 0.0f, 1.0f);
    rgb[i * 3 + 0] = uint8_t(255 * std::clamp(3 * t, 0.0f, 1.0f));
    rgb[i * 3 + 1] = uint8_t(255 * std::clamp(3 * t - 1, 0.0f, 1.0f));
    rgb[i * 3 + 2] = uint8_t(255 * std::clamp(3 * t - 2, 0.0f, 1.0f));
  }
  std::vector<uint8_t> rgba(size_t(w) * h * 4, 255);
  for (size_t i = 0; i < heat.size(); ++i) std::copy_n(&rgb[i * 3], 3, &rgba[i * 4]);
  const std::vector<uint8_t> png = encode_png(rgba.data(), uint32_t(w), uint32_t(h));
  std::ofstream out(file, std::ios::binary);
  out.write(reinterpret_cast<const char*>(png.data()), std::streamsize(png.size()));
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char ch : protocol::safe_text(s)) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

// What a job's render gives the report: the encoded image and what ran.
struct Rendered {
  std::vector<uint8_t> bytes;
  std::vector<std::pair<std::string, double>> passes;  // name, GPU ms (summed over samples)
  std::map<std::string, std::string> effects;          // effect -> rung that ran
  uint32_t samples = 1;
  double render_ms = 0, encode_ms = 0;
};

// Where jobs render: this process's renderer, or a daemon's /v1/render.
class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string device() = 0;
  // A job's image; a scene is uploaded at its first job (upload_ms says how long that took).
  virtual Rendered render(const std::string& scene, const protocol::RenderParams& p) = 0;
  // The report's device-wide counters: validation messages and non-finite values.
  virtual json counters() = 0;
  std::map<std::string, double> upload_ms;
};

class LocalBackend : public Backend {
 public:
  LocalBackend(const vk::ContextOptions& o, const std::map<std::string, LoadedScene>& scenes) : renderer_(o), scenes_(scenes) {}
  ~LocalBackend() override { gpu_.clear(); }  // before the renderer
  std::string device() override { return renderer_.context().device_name(); }
  Rendered render(const std::string& scene, const protocol::RenderParams& p) override {
    if (!gpu_.count(scene)) {
      auto t = Clock::now();
      gpu_[scene] = renderer_.upload(scenes_.at(scene).scene);
      upload_ms[scene] = ms_since(t);
    }
    Rendered out;
    auto t = Clock::now();
    RenderResult r = renderer_.render(*gpu_[scene], p.frame_settings());
    out.render_ms = ms_since(t);
    t = Clock::now();
    out.bytes = encode_image(r, p.encode_settings());
    out.encode_ms = ms_since(t);
    for (auto& ps : r.passes) out.passes.emplace_back(ps.name, ps.gpu_ms);
    for (auto& e : r.effects)
      if (e.added) out.effects[e.name] = e.rung;
    out.samples = r.samples;
    return out;
  }
  json counters() override {
    return {{"validation_messages", renderer_.context().validation_messages()}, {"nonfinite_values", renderer_.nonfinite_values()}};
  }

 private:
  Renderer renderer_;
  const std::map<std::string, LoadedScene>& scenes_;
  std::map<std::string, std::unique_ptr<GpuScene>> gpu_;
};

// A daemon's answer that is not the expected status, as an error naming what it said (its
// problem's detail, printable), never its raw bytes.
[[noreturn]] void refused(const std::string& what, const client::HttpResponse& r) {
  json j = json::parse(r.body, nullptr, false);
  std::string detail = j.is_object() && j.contains("detail") && j["detail"].is_string() ? j["detail"].get<std::string>() : "";
  throw std::runtime_error(what + ": HTTP " + std::to_string(r.status) + (detail.empty() ? "" : ": " + protocol::printable(detail, 400)));
}

// The items of a header the daemon writes as "a, b, c" ("none" has no "=" and gives nothing).
std::vector<std::string> header_list(const std::string& value) {
  std::vector<std::string> items;
  for (size_t pos = 0; pos < value.size();) {
    size_t end = value.find(", ", pos);
    items.push_back(value.substr(pos, end == std::string::npos ? std::string::npos : end - pos));
    pos = end == std::string::npos ? value.size() : end + 2;
  }
  return items;
}

// --server: each scene POSTed once to /v1/scenes, each job a GET /v1/render of it.
class RemoteBackend : public Backend {
 public:
  RemoteBackend(std::string host, uint16_t port, std::string token, const std::map<std::string, LoadedScene>& scenes)
      : host_(std::move(host)), port_(port), scenes_(scenes) {
    if (!token.empty()) headers_["Authorization"] = "Bearer " + token;
    client::HttpResponse r = client::http_request(host_, port_, "GET", "/healthz", "", "", 30, headers_);
    if (r.status != 200) refused("GET /healthz", r);
    health_ = json::parse(r.body, nullptr, false);
  }
  std::string device() override {
    const json* name = health_.is_object() && health_.contains("device") && health_["device"].is_object() &&
                               health_["device"].contains("name") && health_["device"]["name"].is_string()
                           ? &health_["device"]["name"]
                           : nullptr;
    return protocol::printable(name ? name->get<std::string>() : "a showroomd", 200) + " (" + host_ + ":" + std::to_string(port_) + ")";
  }
  Rendered render(const std::string& scene, const protocol::RenderParams& p) override {
    if (!ids_.count(scene)) {
      const LoadedScene& ls = scenes_.at(scene);
      auto t = Clock::now();
      if (ls.body.empty()) {
        ids_[scene] = "default";  // the daemon's embedded scene, the same as builtin:default
      } else {
        client::HttpResponse r = request("POST", "/v1/scenes", ls.body, ls.content_type);
        json j = json::parse(r.body, nullptr, false);
        if ((r.status != 200 && r.status != 201) || !j.is_object() || !j.contains("id") || !j["id"].is_string())
          refused("POST /v1/scenes (" + scene + ")", r);
        ids_[scene] = j["id"];
      }
      upload_ms[scene] = ms_since(t);
    }
    protocol::RenderParams q = p;
    q.scene = ids_[scene];
    q.priority_batch = true;  // a CI job yields to interactive work on a shared daemon
    std::string target = "/v1/render" + client::query_string(q.to_query());
    auto t = Clock::now();
    client::HttpResponse r = request("GET", target, "", "");
    if (r.status != 200) refused("GET /v1/render", r);
    Rendered out;
    out.render_ms = ms_since(t);  // the request's whole time: render, encode and transfer
    out.bytes.assign(r.body.begin(), r.body.end());
    // Server-Timing: "gbuffer;dur=12.3, lighting;dur=4.5, samples;desc=\"16\"".
    for (const std::string& item : header_list(r.header("server-timing"))) {
      size_t semi = item.find(';');
      if (semi == std::string::npos) continue;
      std::string name = item.substr(0, semi), attr = item.substr(semi + 1);
      if (name == "queue") continue;  // the wait before the GPU, not a pass
      if (attr.rfind("dur=", 0) == 0) out.passes.emplace_back(name, std::strtod(attr.c_str() + 4, nullptr));
      else if (name == "samples" && attr.rfind("desc=\"", 0) == 0) out.samples = uint32_t(std::strtoul(attr.c_str() + 6, nullptr, 10));
    }
    // X-Showroom-Effects: "ao=hbao-8, shadows=vsm" or "none".
    for (const std::string& item : header_list(r.header("x-showroom-effects")))
      if (size_t eq = item.find('='); eq != std::string::npos) out.effects[item.substr(0, eq)] = item.substr(eq + 1);
    std::string stages = r.header("x-showroom-stages");  // "..., encode;dur=3.2"
    if (size_t e = stages.find("encode;dur="); e != std::string::npos) out.encode_ms = std::strtod(stages.c_str() + e + 11, nullptr);
    return out;
  }
  json counters() override {  // the daemon's, since it started: not only this batch's; null when it is gone
    json out = {{"validation_messages", nullptr}, {"nonfinite_values", nullptr}};
    try {
      client::HttpResponse r = client::http_request(host_, port_, "GET", "/healthz", "", "", 30, headers_);
      json j = json::parse(r.body, nullptr, false);
      if (r.status == 200 && j.is_object() && j.contains("validation") && j["validation"].is_object())
        for (const char* k : {"messages", "nonfinite_values"})
          if (j["validation"].contains(k) && j["validation"][k].is_number_unsigned())
            out[std::string(k) == "messages" ? "validation_messages" : k] = j["validation"][k];
    } catch (const std::exception&) {
    }
    return out;
  }

 private:
  // A request asked again where another try may be answered: a connection refused or cut (a
  // replica that went away), 502/503/504 (draining, or the balancer's own retry spent) and 429
  // (the queue full), after the answer's Retry-After (1 s without one, at most 10 s). Five tries
  // in all; each retry is said on stderr. Both are safe to repeat: an upload is stored under its
  // content hash, a render changes nothing.
  client::HttpResponse request(const std::string& method, const std::string& target, const std::string& body,
                               const std::string& content_type) {
    constexpr int kTries = 5;
    const std::string what = method + " " + target.substr(0, target.find('?'));
    for (int attempt = 1;; ++attempt) {
      std::string why;
      int wait_s = 1;
      try {
        client::HttpResponse r = client::http_request(host_, port_, method, target, body, content_type, 600, headers_);
        if (attempt == kTries || (r.status != 429 && r.status != 502 && r.status != 503 && r.status != 504)) return r;
        why = std::to_string(r.status);
        // Seconds; an HTTP-date (or anything else) keeps the 1 s.
        if (std::string after = r.header("retry-after"); !after.empty() && after.find_first_not_of("0123456789") == std::string::npos)
          wait_s = std::clamp(std::atoi(after.c_str()), 0, 10);
      } catch (const boost::system::system_error& e) {
        // A replica gone: refused, reset or cut before the answer. A timeout is not asked again
        // (each try may take the request's whole 600 s).
        const auto& c = e.code();
        bool gone = c == boost::asio::error::connection_refused || c == boost::asio::error::connection_reset ||
                    c == boost::asio::error::broken_pipe || c == boost::asio::error::eof || c == boost::beast::http::error::end_of_stream;
        if (attempt == kTries || !gone) throw;
        why = protocol::printable(e.what(), 200);
      }
      std::fprintf(stderr, "showroom-batch: %s: %s; asking again in %d s (try %d of %d)\n", what.c_str(), why.c_str(), wait_s,
                   attempt + 1, kTries);
      std::this_thread::sleep_for(std::chrono::seconds(wait_s));
    }
  }

  std::string host_;
  uint16_t port_;
  std::map<std::string, std::string> headers_;
  const std::map<std::string, LoadedScene>& scenes_;
  std::map<std::string, std::string> ids_;  // scene name -> the daemon's id
  json health_;
};

// "http://HOST:PORT[/]" -> host, port; false for anything else (no TLS: put a proxy in front).
bool parse_server_url(const std::string& url, std::string& host, uint16_t& port) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0) return false;
  std::string rest = url.substr(scheme.size());
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  size_t colon = rest.rfind(':');
  std::string p = colon == std::string::npos ? "80" : rest.substr(colon + 1);
  host = rest.substr(0, colon);
  if (host.empty() || host.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789.-") != std::string::npos)
    return false;
  if (p.empty() || p.size() > 5 || p.find_first_not_of("0123456789") != std::string::npos) return false;
  unsigned long v = std::stoul(p);
  if (v == 0 || v > 65535) return false;
  port = uint16_t(v);
  return true;
}

struct Options {
  fs::path manifest, out, golden;
  bool update_golden = false, allow_outside = false, validation = false;
  batch::Threshold threshold;
  std::string device, server, token;
};

// A flag's number: all of it, finite, in [lo, hi]; else the usage error (exit 2).
double number(const std::string& flag, const std::string& text, double lo, double hi) {
  char* end = nullptr;
  double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) {
    std::fprintf(stderr, "showroom-batch: %s takes a number in [%g, %g], got %s\n", flag.c_str(), lo, hi,
                 protocol::safe_text(text).c_str());
    std::exit(2);
  }
  return v;
}

void usage() {
  std::fputs(
      "usage: showroom-batch MANIFEST --out DIR [--golden DIR [--update-golden]] [--threshold-rmse R]\n"
      "                      [--threshold-ssim S] [--allow-outside] [--device NAME] [--validation]\n"
      "                      [--server http://HOST:PORT [--token TOKEN]]\n"
      "       showroom-batch --schema   (prints the manifest's JSON Schema, clients/batch/manifest.schema.json)\n"
      "  Renders the manifest's jobs in this process (--server: through that showroomd's /v1/render, each scene\n"
      "  uploaded once; the token also comes from SHOWROOM_TOKEN); writes DIR/NAME.png|jpeg|exr, DIR/report.json and\n"
      "  DIR/junit.xml. With --golden, each image is compared with the golden of the same name (linear\n"
      "  RMSE at most R, default 0.01, and SSIM at least S, default 0.98); a failure writes DIR/NAME.diff.png.\n"
      "  Exit 0: all good; 1: an image differs (or has no golden); 2: a job failed or the manifest was refused.\n",
      stderr);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "showroom-batch: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--out") o.out = value();
    else if (a == "--golden") o.golden = value();
    else if (a == "--update-golden") o.update_golden = true;
    else if (a == "--allow-outside") o.allow_outside = true;
    else if (a == "--validation") o.validation = true;
    else if (a == "--device") o.device = value();
    else if (a == "--server") o.server = value();
    else if (a == "--token") o.token = value();
    else if (a == "--threshold-rmse") o.threshold.rmse = number(a, value(), 0, 1);
    else if (a == "--threshold-ssim") o.threshold.ssim = number(a, value(), -1, 1);
    else if (a == "--help" || a == "-h") return usage(), 0;
    else if (a == "--schema") return std::printf("%s\n", batch::manifest_schema().dump(2).c_str()), 0;
    else if (!a.empty() && a[0] == '-') return std::fprintf(stderr, "showroom-batch: unknown option %s\n", a.c_str()), usage(), 2;
    else if (o.manifest.empty()) o.manifest = a;
    else return std::fprintf(stderr, "showroom-batch: one manifest at a time\n"), 2;
  }
  if (o.manifest.empty() || o.out.empty()) return usage(), 2;
  if (o.update_golden && o.golden.empty()) return std::fprintf(stderr, "showroom-batch: --update-golden needs --golden DIR\n"), 2;
  std::string host;
  uint16_t port = 0;
  if (!o.server.empty() && !parse_server_url(o.server, host, port))
    return std::fprintf(stderr, "showroom-batch: --server takes http://HOST:PORT, got %s\n", protocol::safe_text(o.server).c_str()), 2;
  if (o.server.empty() && !o.token.empty()) return std::fprintf(stderr, "showroom-batch: --token goes with --server\n"), 2;
  if (o.token.empty())
    if (const char* t = std::getenv("SHOWROOM_TOKEN")) o.token = t;
  if (const char* v = std::getenv("SHOWROOM_VALIDATION")) o.validation = o.validation || std::strcmp(v, "0") != 0;
  auto t_all = Clock::now();
  bool tty = isatty(2);

  // Everything that can be refused is, before anything renders: the manifest, the scenes, the jobs.
  batch::Manifest m;
  std::map<std::string, LoadedScene> scenes;
  std::map<std::string, double> import_ms;
  std::vector<protocol::RenderParams> params;
  protocol::Limits limits;
  try {
    m = batch::load_manifest(o.manifest, o.allow_outside);
    for (auto& [name, file] : m.scenes) {
      bool used = std::any_of(m.jobs.begin(), m.jobs.end(), [&](auto& j) { return j.scene == name; });
      if (!used) continue;
      auto t = Clock::now();
      try {
        scenes.emplace(name, import_scene(file, RenderLimits{}, m.folder, o.allow_outside));
      } catch (const std::exception& e) {
        throw batch::ManifestError("scenes." + name + ": " + e.what());
      }
      import_ms[name] = ms_since(t);
    }
    for (size_t i = 0; i < m.jobs.size(); ++i) {
      try {
        params.push_back(job_params(m.jobs[i], scenes.at(m.jobs[i].scene).scene, limits));
      } catch (const protocol::Problem& p) {
        throw batch::ManifestError("jobs[" + std::to_string(i) + "] (" + m.jobs[i].name + "): " + p.detail());
      }
      if (!o.server.empty() && !params.back().materials.empty())
        throw batch::ManifestError("jobs[" + std::to_string(i) + "] (" + m.jobs[i].name +
                                   ").material: --server renders through /v1/render, which takes no material override (only "
                                   "a stream message does); use a variant, or render in-process");
    }
  } catch (const std::exception& e) {  // ManifestError names the key; anything else is said as it is
    std::fprintf(stderr, "showroom-batch: %s: %s\n", protocol::safe_text(o.manifest.string()).c_str(), protocol::safe_text(e.what()).c_str());
    return 2;
  }
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec || !fs::is_directory(o.out)) {
    std::fprintf(stderr, "showroom-batch: cannot make the output folder %s\n", protocol::safe_text(o.out.string()).c_str());
    return 2;
  }
  if (!o.golden.empty() && o.update_golden) fs::create_directories(o.golden, ec);
  if (!o.golden.empty() && fs::equivalent(o.out, o.golden, ec)) {
    std::fprintf(stderr, "showroom-batch: --golden and --out are the same folder\n");
    return 2;
  }

  vk::ContextOptions vo;
  vo.device_name = o.device;
  vo.validation = o.validation;
  std::unique_ptr<Backend> backend;
  try {
    if (o.server.empty()) backend = std::make_unique<LocalBackend>(vo, scenes);
    else backend = std::make_unique<RemoteBackend>(host, port, o.token, scenes);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "showroom-batch: no renderer: %s\n", protocol::safe_text(e.what()).c_str());
    return 2;
  }
  std::fprintf(stderr, "showroom-batch: %zu jobs over %zu scenes on %s\n", m.jobs.size(), scenes.size(), backend->device().c_str());
  json jobs = json::array();
  int differs = 0, errors = 0;
  std::ostringstream cases;
  for (size_t i = 0; i < m.jobs.size(); ++i) {
    const batch::ManifestJob& job = m.jobs[i];
    const protocol::RenderParams& p = params[i];
    batch::Threshold th = job.threshold.value_or(o.threshold);
    json jr = {{"name", job.name}, {"scene", job.scene}, {"width", p.width}, {"height", p.height},
               {"format", protocol::to_string(p.format)}, {"settings", job.settings}, {"error", nullptr}, {"compare", nullptr}};
    jr["warnings"] = scenes.at(job.scene).scene.warnings;
    std::string failure, error;
    auto t_job = Clock::now();
    try {
      Rendered r = backend->render(job.scene, p);
      jr["render_ms"] = r.render_ms;
      jr["encode_ms"] = r.encode_ms;
      const std::vector<uint8_t>& bytes = r.bytes;
      fs::path file = o.out / (job.name + extension(p.format));
      std::ofstream image(file, std::ios::binary);
      image.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
      image.close();
      if (!image) throw std::runtime_error("cannot write " + file.string());
      jr["file"] = file.string();
      json passes = json::array();
      double gpu_ms = 0;
      for (auto& [name, ms] : r.passes) passes.push_back({{"name", name}, {"ms", ms}}), gpu_ms += ms;
      jr["passes"] = passes;
      jr["gpu_ms"] = gpu_ms;
      jr["samples"] = r.samples;
      jr["effects"] = r.effects.empty() ? json::object() : json(r.effects);
      if (!o.golden.empty()) {
        fs::path golden = o.golden / file.filename();
        if (o.update_golden) {
          fs::copy_file(file, golden, fs::copy_options::overwrite_existing);
          jr["status"] = "updated";
        } else if (!fs::exists(golden)) {
          failure = "no golden " + golden.string() + " (--update-golden writes it)";
        } else {
          Pixels mine = read_pixels(file);
          Comparison c = compare(mine, read_pixels(golden));
          json cj = {{"golden", golden.string()}, {"threshold", {{"rmse", th.rmse}, {"ssim", th.ssim}}}};
          if (!c.same_size) {
            failure = "the golden is another size or has other channels (" + std::to_string(mine.width) + "x" + std::to_string(mine.height) + ")";
          } else {
            cj["rmse"] = c.rmse;
            cj["ssim"] = c.ssim;
            if (c.rmse > th.rmse || c.ssim < th.ssim) {
              char why[160];
              std::snprintf(why, sizeof why, "differs from its golden: RMSE %.5f (at most %.5f), SSIM %.5f (at least %.5f)", c.rmse,
                            th.rmse, c.ssim, th.ssim);
              failure = why;
              fs::path heat = o.out / (job.name + ".diff.png");
              write_heat_map(heat, c.heat, mine.width, mine.height);
              cj["heat_map"] = heat.string();
            }
          }
          jr["compare"] = cj;
        }
      }
      if (!jr.contains("status")) jr["status"] = !failure.empty() ? "differs" : o.golden.empty() ? "rendered" : "ok";
    } catch (const std::exception& e) {
      error = protocol::safe_text(e.what());
      jr["status"] = "error";
      jr["error"] = error;
    }
    if (!failure.empty()) jr["failure"] = failure, ++differs;
    if (!error.empty()) ++errors;
    double job_ms = ms_since(t_job);
    jr["ms"] = job_ms;
    jobs.push_back(jr);
    cases << "    <testcase classname=\"showroom-batch." << xml_escape(job.scene) << "\" name=\"" << xml_escape(job.name)
          << "\" time=\"" << job_ms / 1000 << "\">";
    if (!error.empty()) cases << "<error message=\"" << xml_escape(error) << "\"/>";
    else if (!failure.empty()) cases << "<failure message=\"" << xml_escape(failure) << "\"/>";
    cases << "</testcase>\n";
    std::string line = "[" + std::to_string(i + 1) + "/" + std::to_string(m.jobs.size()) + "] " + job.name + ": " +
                       jr["status"].get<std::string>() + ", " + std::to_string(int(job_ms)) + " ms";
    if (!error.empty()) line += " (" + error + ")";
    if (!failure.empty()) line += " (" + failure + ")";
    if (tty) {
      int done = int(40 * (i + 1) / m.jobs.size());
      std::fprintf(stderr, "\r\033[K[%s%s] %s%s", std::string(done, '#').c_str(), std::string(40 - done, ' ').c_str(), line.c_str(),
                   i + 1 == m.jobs.size() ? "\n" : "");
    } else {
      std::fprintf(stderr, "showroom-batch: %s\n", line.c_str());
    }
  }
  double wall = ms_since(t_all);
  json totals = {{"jobs", m.jobs.size()}, {"differs", differs}, {"errors", errors}, {"wall_ms", wall},
                 {"import_ms", import_ms}, {"upload_ms", backend->upload_ms}};
  json counters = backend->counters();
  json report = {{"manifest", fs::absolute(o.manifest).string()},
                 {"device", backend->device()},
                 {"server", o.server.empty() ? json() : json(o.server)},
                 {"validation_messages", counters["validation_messages"]},
                 {"nonfinite_values", counters["nonfinite_values"]},
                 {"totals", totals},
                 {"jobs", jobs}};
  std::ofstream report_file(o.out / "report.json");
  report_file << protocol::json_text(report, 2) << "\n";
  std::ofstream junit(o.out / "junit.xml");
  junit << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites>\n  <testsuite name=\"showroom-batch\" tests=\"" << m.jobs.size()
        << "\" failures=\"" << differs << "\" errors=\"" << errors << "\" time=\"" << wall / 1000 << "\">\n"
        << cases.str() << "  </testsuite>\n</testsuites>\n";
  junit.close();
  report_file.close();
  if (!report_file || !junit) {
    std::fprintf(stderr, "showroom-batch: cannot write report.json or junit.xml in %s\n", protocol::safe_text(o.out.string()).c_str());
    return 2;
  }
  std::fprintf(stderr, "showroom-batch: %zu jobs in %.1f s: %d differ, %d failed; report %s\n", m.jobs.size(), wall / 1000, differs,
               errors, (o.out / "report.json").string().c_str());
  backend.reset();
  return errors ? 2 : differs ? 1 : 0;
}
