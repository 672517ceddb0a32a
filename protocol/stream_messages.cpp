#include "stream_messages.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/ladder.h"
#include "options.h"
#include "problem.h"

namespace showroom::protocol {

using nlohmann::json;

namespace {

std::array<float, 3> vec3(const json& v, const char* name) {
  if (!v.is_array() || v.size() != 3) throw bad_request(std::string("'") + name + "' must be [x, y, z]");
  std::array<float, 3> out{};
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()) || std::abs(v[i].get<double>()) > kMaxCoordinate)
      throw bad_request(std::string("'") + name + "' must hold three finite numbers of magnitude at most 1e30");
    out[i] = v[i].get<float>();
  }
  return out;
}

double number(const json& o, const char* name, double lo, double hi) {
  if (!o.contains(name) || !o[name].is_number() || !std::isfinite(o[name].get<double>()) || o[name].get<double>() < lo ||
      o[name].get<double>() > hi)
    throw bad_request(std::string("'") + name + "' must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return o[name].get<double>();
}

void apply_camera(RenderParams& p, const json& c, const StreamScene& scene) {
  if (!c.is_object()) throw bad_request("'camera' must be an object: {eye, target, up, yfov} or {orbit}");
  p.camera.reset();
  if (c.contains("orbit")) {
    // Around the centre of the scene's bounds: yaw about +Y from +Z, pitch up from the horizon.
    const json& o = c["orbit"];
    if (!o.is_object()) throw bad_request("'orbit' must be {yaw, pitch, distance}");
    double yaw = number(o, "yaw", -1e6, 1e6) * M_PI / 180.0;
    double pitch = std::clamp(number(o, "pitch", -90, 90), -89.9, 89.9) * M_PI / 180.0;
    double dist = number(o, "distance", 1e-6, 1e9);
    auto& ctr = scene.center;
    p.eye = std::array<float, 3>{float(ctr[0] + dist * std::cos(pitch) * std::sin(yaw)), float(ctr[1] + dist * std::sin(pitch)),
                                 float(ctr[2] + dist * std::cos(pitch) * std::cos(yaw))};
    p.target = ctr;
    p.up = std::array<float, 3>{0, 1, 0};
  } else {
    if (!c.contains("eye") || !c.contains("target")) throw bad_request("'camera' needs eye and target, or orbit");
    p.eye = vec3(c["eye"], "eye");
    p.target = vec3(c["target"], "target");
    if (*p.eye == *p.target) throw bad_request("'eye' and 'target' are the same point");
    p.up = c.contains("up") ? vec3(c["up"], "up") : std::array<float, 3>{0, 1, 0};
    if ((*p.up)[0] == 0 && (*p.up)[1] == 0 && (*p.up)[2] == 0) throw bad_request("'up' must not be zero");
  }
  if (c.contains("yfov")) p.yfov_degrees = float(number(c, "yfov", kMinYfovDegrees, kMaxYfovDegrees));
}

void apply_variant(RenderParams& p, const json& v, const StreamScene& scene) {
  if (v.is_null() || (v.is_string() && v.get<std::string>().empty())) {
    p.variant.clear();  // back to the default materials
    return;
  }
  if (!v.is_string()) throw bad_request("'variant' must be a variant name (or null for the defaults)");
  std::string name = v;
  if (std::find(scene.variants.begin(), scene.variants.end(), name) == scene.variants.end()) {
    std::string known;
    for (auto& n : scene.variants) known += (known.empty() ? "" : ", ") + n;
    throw bad_request("the scene has no variant " + quote(name) + "; it has: " + (known.empty() ? "none" : known));
  }
  p.variant = name;
}

void apply_material(RenderParams& p, const json& m, const StreamScene& scene) {
  if (!m.is_object()) throw bad_request("'material' must be {name or index, and factors}");
  uint32_t index = 0;
  if (m.contains("index")) {
    if (!m["index"].is_number_integer() || m["index"].get<int64_t>() < 0 || m["index"].get<int64_t>() >= int64_t(scene.materials.size()))
      throw bad_request("material 'index' must be in [0, " + std::to_string(scene.materials.size()) + ")");
    index = m["index"].get<uint32_t>();
  } else if (m.contains("name") && m["name"].is_string()) {
    auto it = std::find(scene.materials.begin(), scene.materials.end(), m["name"].get<std::string>());
    if (it == scene.materials.end()) throw bad_request("no material is named " + quote(m["name"].get<std::string>()));
    index = uint32_t(it - scene.materials.begin());
  } else {
    throw bad_request("'material' needs a 'name' or an 'index'");
  }
  auto o = MaterialOverride::from_json(m, index);
  // Merge with earlier overrides of the same material: every factor a message leaves out keeps
  // the value an earlier one gave.
  using MO = MaterialOverride;
  for (auto& old : p.materials) {
    if (old.material != index) continue;
    auto keep = [&](auto member) {
      if (!(o.*member)) o.*member = old.*member;
    };
    keep(&MO::base_color), keep(&MO::metallic), keep(&MO::roughness), keep(&MO::emissive), keep(&MO::clearcoat);
    keep(&MO::clearcoat_roughness), keep(&MO::flake_density), keep(&MO::flake_size), keep(&MO::flake_roughness);
    keep(&MO::flip_strength), keep(&MO::flake_color), keep(&MO::flip_color), keep(&MO::sheen_color), keep(&MO::sheen_roughness);
  }
  std::erase_if(p.materials, [&](auto& x) { return x.material == index; });
  p.materials.push_back(o);
}

void apply_output(RenderParams& p, const json& v, const Limits& limits, ImageFormat color_format) {
  std::string list;
  if (v.is_string()) list = v;
  else if (v.is_array())
    for (auto& x : v) list += (list.empty() ? "" : ",") + (x.is_string() ? x.get<std::string>() : std::string("?"));
  else throw bad_request("'output' must be an output name or a list of them");
  auto parsed = RenderParams::from_query({{"output", list}}, limits);
  p.outputs = parsed.outputs;
  p.format = p.color_only() ? color_format : ImageFormat::exr;
}

void apply_size(RenderParams& p, const json& v, const Limits& limits) {
  if (!v.is_object()) throw bad_request("'size' must be {width, height}");
  double w = number(v, "width", 1, limits.max_width), h = number(v, "height", 1, limits.max_height);
  if (w != std::floor(w) || h != std::floor(h)) throw bad_request("'size' width and height are whole pixels");
  p.width = int(w);
  p.height = int(h);
}

std::pair<uint32_t, uint32_t> parse_pick(const RenderParams& p, const json& v) {
  if (!v.is_object()) throw bad_request("'pick' must be {x, y} in pixels");
  double x = number(v, "x", 0, p.width - 1e-9), y = number(v, "y", 0, p.height - 1e-9);
  return {uint32_t(x), uint32_t(y)};
}

StreamUpdate::Ladder parse_ladder(const json& v) {
  if (!v.is_object() || !v.contains("effect") || !v["effect"].is_string())
    throw bad_request("'ladder' must be {\"effect\": NAME, \"frames\": 1.." + std::to_string(kMaxLadderFrames) + "}");
  StreamUpdate::Ladder l;
  l.effect = v["effect"].get<std::string>();
  if (!is_effect_token(l.effect))
    throw bad_request("'ladder' effect must be an effect's name (GET /v1/effects lists them)");
  if (v.contains("frames")) {
    double f = number(v, "frames", 1, kMaxLadderFrames);
    if (f != std::floor(f)) throw bad_request("'ladder' frames must be a whole number in 1.." + std::to_string(kMaxLadderFrames));
    l.frames = uint32_t(f);
  }
  if (v.contains("truth")) {
    auto t = v["truth"].is_string() ? ladder_truth_from(v["truth"].get<std::string>()) : std::nullopt;
    if (!t) throw bad_request("'ladder' truth must be auto, model, path or direct");
    l.truth = *t;
  }
  for (auto& [k, x] : v.items())
    if (k != "effect" && k != "frames" && k != "truth")
      throw bad_request("'ladder' takes effect, frames and truth, not " + quote(k));
  return l;
}

std::string message_keys() {
  std::string keys = "camera, variant, material, output, size, pick, ladder";
  for (auto& o : render_options())
    if (o.stream_message) keys += ", " + o.name;
  return keys;
}

}  // namespace

StreamScene stream_scene_of(const std::string& id, const scene::Scene& sc) {
  StreamScene info;
  info.id = id;
  info.variants = sc.variants;
  for (auto& m : sc.materials) info.materials.push_back(m.name);
  info.nodes = sc.node_names;
  glm::vec3 c = sc.bounds.center();
  info.center = {c.x, c.y, c.z};
  info.radius = sc.bounds.radius();
  return info;
}

StreamUpdate parse_stream_message(std::string_view text, int64_t last_seq, const RenderParams& current,
                                  const StreamScene& scene, const Limits& limits, ImageFormat color_format) {
  json m = json::parse(text, nullptr, false);
  if (m.is_discarded()) {
    std::string why = "not JSON";
    try {
      [[maybe_unused]] json again = json::parse(text);  // parsed again only for the error's text
    } catch (const json::exception& e) {
      why += std::string(": ") + e.what();
    }
    throw StreamMessageError(std::nullopt, 400, why);
  }
  if (!m.is_object()) throw StreamMessageError(std::nullopt, 400, "a message is a JSON object with a 'seq' and one change");
  if (!m.contains("seq") || !m["seq"].is_number_integer())
    throw StreamMessageError(std::nullopt, 400, "a message needs an integer 'seq', increasing with every message");
  int64_t seq = m["seq"].is_number_unsigned() && m["seq"].get<uint64_t>() > uint64_t(INT64_MAX) ? INT64_MAX : m["seq"].get<int64_t>();
  if (seq <= last_seq)
    throw StreamMessageError(std::nullopt, 400,
                             "seq " + std::to_string(seq) + " is not above the last one, " + std::to_string(last_seq));
  StreamUpdate u;
  u.seq = seq;
  u.params = current;
  try {
    bool known = false;
    for (auto& [key, value] : m.items()) {
      if (key == "seq") continue;
      known = true;
      if (key == "camera") apply_camera(u.params, value, scene), u.changes_frame = u.moves_camera = true;
      else if (key == "variant") apply_variant(u.params, value, scene), u.changes_frame = true;
      else if (key == "material") apply_material(u.params, value, scene), u.changes_frame = true;
      else if (key == "output") apply_output(u.params, value, limits, color_format), u.changes_frame = true;
      else if (key == "size") apply_size(u.params, value, limits), u.changes_frame = true;
      else if (key == "pick") u.pick = parse_pick(u.params, value);
      else if (key == "ladder") u.ladder = parse_ladder(value);
      else if (auto* o = find_option(key); o && o->stream_message) {
        // An option of the table, as its query text: a JSON string, or a number as written.
        std::string text;
        if (o->kind == OptionSpec::Kind::map && value.is_object()) {  // {"ao": "hbao-8"}: ao:hbao-8
          for (auto& [k, v] : value.items()) {
            if (!v.is_string()) throw bad_request("'" + key + "' values must be strings, like {\"ao\": \"hbao-8\"}");
            text += (text.empty() ? "" : ",") + k + ":" + v.get<std::string>();
          }
        } else if (value.is_string() || value.is_number() || value.is_boolean()) {
          text = value.is_string() ? value.get<std::string>() : value.dump();  // true/false as the query writes them
        } else {
          throw bad_request("'" + key + "' takes a string, a number or a boolean, as the query parameter of the same name");
        }
        o->apply(u.params, text, limits);
        if (!o->stream_only) u.changes_frame = true;  // refine is the session's, not the frame's
      } else {
        throw bad_request("unknown message key " + quote(key) + "; known: " + message_keys());
      }
    }
    if (!known) throw bad_request("the message changes nothing; give one of " + message_keys());
  } catch (const Problem& p) {
    throw StreamMessageError(seq, p.status, p.detail());
  } catch (const json::exception& e) {
    throw StreamMessageError(seq, 400, std::string("malformed message: ") + e.what());
  }
  return u;
}

}  // namespace showroom::protocol
