// The option table: every render parameter once (name, type, range, default, help, how it
// applies and how it prints), feeding the query parser, to_query, the CLI, the stream, OpenAPI,
// the batch manifest's schema and docs/api.md. Effects' parameters come from their declarations.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>

#include "core/effect_param.h"
#include "options.h"
#include "problem.h"
#include "query_decode.h"
#include "render_params.h"

namespace showroom::protocol {

namespace {
using Kind = OptionSpec::Kind;

std::vector<std::string> output_names() {
  std::vector<std::string> n;
  for (int i = 0; i < output_count(); ++i) n.push_back(to_string(Output(i)));
  return n;
}

std::string number_text(float f) { return shortest(f); }

std::vector<OptionSpec> make_options() {
  std::vector<OptionSpec> o;
  auto add = [&](OptionSpec s) { o.push_back(std::move(s)); };
  add({"width", Kind::integer, 1, 0, {}, "512", "output width in pixels (at most --max-width)", true, false,
       [](RenderParams& p, const std::string& v, const Limits& l) { p.width = parse_int("width", v, 1, l.max_width); },
       [](const RenderParams& p) { return std::optional<std::string>(std::to_string(p.width)); }});
  add({"height", Kind::integer, 1, 0, {}, "512", "output height in pixels (at most --max-height)", true, false,
       [](RenderParams& p, const std::string& v, const Limits& l) { p.height = parse_int("height", v, 1, l.max_height); },
       [](const RenderParams& p) { return std::optional<std::string>(std::to_string(p.height)); }});
  add({"format", Kind::choice, 0, 0, {"png", "jpeg", "webp", "exr"}, "png (exr for float outputs)",
       "the file: PNG, JPEG or WebP of the tone-mapped frame, or EXR (32-bit float channels) of linear HDR and every float "
       "output; the HDR colour is rendered in half float (11 significant bits, at most 65504)",
       true, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "png") p.format = ImageFormat::png;
         else if (v == "jpeg" || v == "jpg") p.format = ImageFormat::jpeg;
         else if (v == "webp") p.format = ImageFormat::webp;
         else if (v == "exr") p.format = ImageFormat::exr;
         else throw bad_request("parameter 'format' must be png, jpeg, webp or exr, got " + quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.format)); }});
  add({"output", Kind::list, 0, 0, output_names(), "color",
       "a comma list of outputs; anything but color is float data and comes as EXR, several outputs as one multi-layer EXR",
       true, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         p.outputs.clear();
         std::stringstream ss(v);
         std::string name;
         while (std::getline(ss, name, ',')) {
           std::optional<Output> found = find_output(name);
           if (!found)
             throw bad_request("parameter 'output' names unknown output " + quote(name) + "; known: " + join(output_names()));
           if (std::find(p.outputs.begin(), p.outputs.end(), *found) != p.outputs.end())
             throw bad_request("parameter 'output' names " + quote(name) + " twice");
           p.outputs.push_back(*found);
         }
         if (p.outputs.empty() || v.back() == ',')
           throw bad_request("parameter 'output' must be a comma list of outputs, like color,depth");
       },
       [](const RenderParams& p) -> std::optional<std::string> {
         if (p.color_only()) return std::nullopt;
         std::string s;
         for (Output x : p.outputs) s += (s.empty() ? "" : ",") + std::string(to_string(x));
         return s;
       }});
  add({"explain", Kind::flag, 0, 0, {"1", "0"}, "0",
       "1: answer the frame graph as JSON (passes, which run and why, images, lifetimes, memory) without rendering", false,
       false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "1" || v == "true") p.explain = true;
         else if (v == "0" || v == "false") p.explain = false;
         else throw bad_request("parameter 'explain' must be 1 or 0, got " + quote(v));
       },
       [](const RenderParams& p) { return p.explain ? std::optional<std::string>("1") : std::nullopt; }});
  add({"priority", Kind::choice, 0, 0, {"auto", "batch"}, "auto",
       "the render queue's class for this request: auto (interactive, or batch for a reference rung or more than 16 "
       "samples) or batch (yields to interactive work); it can be lowered, never raised",
       false, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "auto") p.priority_batch = false;
         else if (v == "batch") p.priority_batch = true;
         else throw bad_request("parameter 'priority' must be auto or batch, got " + quote(v));
       },
       [](const RenderParams& p) { return p.priority_batch ? std::optional<std::string>("batch") : std::nullopt; }});
  add({"quality", Kind::choice, 0, 0, {"off", "draft", "balanced", "high", "reference"}, "balanced",
       "every effect's rung at once (off: the bare frame); effects= overrides it per effect. A number 1..100 is read as "
       "jpeg_quality, as before",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (!v.empty() && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; })) {
           p.jpeg_quality = parse_int("quality", v, 1, 100);  // the old meaning, kept for JPEG
           return;
         }
         for (int i = 0; i < kQualityCount; ++i)
           if (v == to_string(Quality(i))) {
             p.quality = Quality(i);
             return;
           }
         throw bad_request("parameter 'quality' must be off, draft, balanced, high or reference (or a JPEG quality 1..100), got " +
                           quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.quality)); }});
  add({"effects", Kind::map, 0, 0, {}, "",
       "per effect, a rung, off, or auto (the quality's): ao:hbao-8,shadows:off (GET /v1/effects lists them); overrides quality",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         for (auto& [name, e] : p.effects) e.enabled = true, e.rung.clear();  // the latest list replaces the last
         std::stringstream ss(v);
         std::string item;
         std::vector<std::string> seen;
         while (std::getline(ss, item, ',')) {
           auto colon = item.find(':');
           std::string name = item.substr(0, colon), rung = colon == std::string::npos ? "" : item.substr(colon + 1);
           if (!is_effect_token(name) || !is_effect_token(rung))
             throw bad_request("parameter 'effects' must be a comma list of EFFECT:RUNG, EFFECT:off or EFFECT:auto, like ao:hbao-8, got " +
                               quote(v));
           if (std::find(seen.begin(), seen.end(), name) != seen.end())
             throw bad_request("parameter 'effects' names " + quote(name) + " twice");
           seen.push_back(name);
           EffectSettings& e = p.effects[name];
           e.enabled = rung != "off";
           e.rung = rung == "off" || rung == "auto" ? "" : rung;  // auto: the quality's (or the budget's)
         }
         if (seen.empty() || v.back() == ',')
           throw bad_request("parameter 'effects' must be a comma list of EFFECT:RUNG, EFFECT:off or EFFECT:auto, like ao:hbao-8");
       },
       [](const RenderParams& p) -> std::optional<std::string> {
         std::string s;
         // An effect named only to be the quality's (auto) stays named, so that an unknown name is
         // still refused after a round trip; one that only carries parameters is left out.
         for (auto& [name, e] : p.effects)
           if (!e.enabled || !e.rung.empty() || e.params.empty())
             s += (s.empty() ? "" : ",") + name + ":" + (!e.enabled ? "off" : e.rung.empty() ? "auto" : e.rung);
         return s.empty() ? std::nullopt : std::optional<std::string>(s);
       }});
  add({"budget_ms", Kind::number, 0.001, 1e6, {}, "",
       "a GPU time budget for the effects: per effect the best rung whose cost measured on this device fits (a stream's off: none again)",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "off") p.budget_ms.reset();
         else p.budget_ms = parse_float("budget_ms", v, 0.001, 1e6);
       },
       [](const RenderParams& p) { return p.budget_ms ? std::optional<std::string>(number_text(float(*p.budget_ms))) : std::nullopt; }});
  // Every effect's parameters, as each effect declares them (renderer/effects/<effect>_params.h):
  // a row each, mapped onto the effect's settings by key.
  for (std::span<const EffectParam> params : all_effect_params())
    for (const EffectParam& e : params) {
      const std::string name = e.name, effect = e.effect, key = e.key;
      const double lo = e.min, hi = e.max;
      const bool integer = e.integer;
      add({name, integer ? Kind::integer : Kind::number, lo, hi, {}, e.default_text, e.help, true, true,
           [=](RenderParams& p, const std::string& v, const Limits&) {
             p.effects[effect].params[key] = integer ? double(parse_int(name, v, long(lo), long(hi))) : parse_float(name, v, lo, hi);
           },
           [=](const RenderParams& p) -> std::optional<std::string> {
             auto it = p.effects.find(effect);
             if (it == p.effects.end() || !it->second.params.count(key)) return std::nullopt;
             return number_text(float(it->second.params.at(key)));
           }});
    }
  add({"samples", Kind::choice, 0, 0, {"1", "4", "16", "64", "256"}, "1",
       "renders of the whole frame, jittered and filtered in linear HDR (anti-aliasing): the same as effects=aa:samples-N "
       "(1: aa:none, 256: aa:reference); Server-Timing sums the passes over them. Unset, the quality level's aa: fxaa at "
       "draft, balanced and high",
       false, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v != "1" && v != "4" && v != "16" && v != "64" && v != "256")
           throw bad_request("parameter 'samples' must be 1, 4, 16, 64 or 256, got " + quote(v));
         EffectSettings& e = p.effects["aa"];
         e.enabled = true;
         e.rung = v == "1" ? "none" : v == "256" ? "reference" : "samples-" + v;
       },
       [](const RenderParams& p) -> std::optional<std::string> {
         auto e = p.effects.find("aa");
         if (e == p.effects.end() || !e->second.enabled) return std::nullopt;
         const std::string& r = e->second.rung;
         if (r == "none") return "1";
         if (r == "reference") return "256";
         if (r.rfind("samples-", 0) == 0) return r.substr(8);
         return std::nullopt;
       }});
  {
    OptionSpec refine{
        "refine", Kind::choice, 0, 0, {"1", "4", "16", "64", "256"}, "64",
        "streams: while the view rests, frames refined with 4, 16, 64... jittered samples (aa:samples-N) up to this many, "
        "then none; 1 or false: no refinement, true: 64. Any message starts over at one sample",
        true, true,
        [](RenderParams& p, const std::string& v, const Limits&) {
          if (v == "false" || v == "off") p.refine = 1;
          else if (v == "true" || v == "on") p.refine = 64;
          else if (v == "1" || v == "4" || v == "16" || v == "64" || v == "256") p.refine = uint32_t(std::stoi(v));
          else throw bad_request("parameter 'refine' must be 1, 4, 16, 64, 256, true or false, got " + quote(v));
        },
        [](const RenderParams& p) -> std::optional<std::string> {
          if (p.refine == 64) return std::nullopt;
          return std::to_string(p.refine);
        }};
    refine.stream_only = true;
    add(std::move(refine));
    OptionSpec interactive{
        "interactive_ms", Kind::number, 1, 60000, {}, "off",
        "streams: dynamic resolution. Frames that answer camera moves render at the largest fraction of the size (0.25 to "
        "1 of width and height) whose measured cost fits this many ms, upscaled on the GPU (bilinear); the resting view "
        "comes at full size. The frame header's scale says which. off: always full size",
        true, true,
        [](RenderParams& p, const std::string& v, const Limits&) {
          if (v == "off") p.interactive_ms.reset();
          else p.interactive_ms = parse_float("interactive_ms", v, 1, 60000);
        },
        [](const RenderParams& p) {
          return p.interactive_ms ? std::optional<std::string>(number_text(float(*p.interactive_ms))) : std::nullopt;
        }};
    interactive.stream_only = true;
    add(std::move(interactive));
  }
  add({"specular", Kind::choice, 0, 0, {"ggx", "blinn-phong"}, "ggx",
       "the lobe of direct specular: GGX, or the Porsche showcase's normalized Blinn-Phong; the same as effects=specular:RUNG", true,
       true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v != "ggx" && v != "blinn-phong") throw bad_request("parameter 'specular' must be ggx or blinn-phong, got " + quote(v));
         p.effects["specular"].enabled = true;
         p.effects["specular"].rung = v;
       },
       [](const RenderParams& p) -> std::optional<std::string> {
         auto e = p.effects.find("specular");
         if (e == p.effects.end() || !e->second.enabled || e->second.rung.empty()) return std::nullopt;
         return e->second.rung;
       }});
  add({"env", Kind::text, 0, 0, {}, "studio",
       "the environment that lights the scene: studio (built in: soft boxes over a dim gradient), none, or an id from "
       "POST /v1/environments",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v.empty() || v.size() > 128 || !std::all_of(v.begin(), v.end(), [](char c) {
               return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' || c == '.';
             }))
           throw bad_request("parameter 'env' must be studio, none or an environment id (letters, digits, - _ .), got " + quote(v));
         p.environment.id = v;
       },
       [](const RenderParams& p) { return std::optional<std::string>(p.environment.id); }});
  add({"env_intensity", Kind::number, 0, 1e6, {}, "1", "a multiplier of the environment's radiance (light and backdrop)", true, true,
       [](RenderParams& p, const std::string& v, const Limits&) { p.environment.intensity = parse_float("env_intensity", v, 0, 1e6); },
       [](const RenderParams& p) { return std::optional<std::string>(number_text(p.environment.intensity)); }});
  add({"env_rotation", Kind::number, -3600, 3600, {}, "0", "the environment's rotation about +Y, degrees", true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         p.environment.rotation_degrees = parse_float("env_rotation", v, -3600, 3600);
       },
       [](const RenderParams& p) { return std::optional<std::string>(number_text(p.environment.rotation_degrees)); }});
  add({"background", Kind::choice, 0, 0, {"studio", "env", "color", "transparent"}, "studio",
       "what is behind the scene: the studio sweep (the stage's floor_color as lit, up to backdrop_color: the floor fades "
       "into it with no edge), the environment, background_color (default a dark gradient), or nothing (alpha 0 in PNG "
       "and EXR; JPEG gets the colour)",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "studio") p.environment.background = Background::studio;
         else if (v == "env") p.environment.background = Background::env;
         else if (v == "color") p.environment.background = Background::color;
         else if (v == "transparent") p.environment.background = Background::transparent;
         else throw bad_request("parameter 'background' must be studio, env, color or transparent, got " + quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.environment.background)); }});
  add({"background_color", Kind::vec3, 0, 1e6, {}, "", "the colour of background=color, linear r,g,b (without it: the studio gradient)", true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         auto c = parse_vec3("background_color", v);
         for (float x : c)
           if (!(x >= 0.0f && x <= 1e6f)) throw bad_request("parameter 'background_color' must be three numbers from 0 to 1e6, got " + quote(v));
         p.environment.background_color = c;
       },
       [](const RenderParams& p) {
         return p.environment.background_color ? std::optional<std::string>(vec3_string(*p.environment.background_color)) : std::nullopt;
       }});
  add({"jpeg_quality", Kind::integer, 1, 100, {}, "90", "JPEG quality", false, false,
       [](RenderParams& p, const std::string& v, const Limits&) { p.jpeg_quality = parse_int("jpeg_quality", v, 1, 100); },
       [](const RenderParams& p) {
         return p.format == ImageFormat::jpeg ? std::optional<std::string>(std::to_string(p.jpeg_quality)) : std::nullopt;
       }});
  add({"webp_quality", Kind::integer, 1, 100, {}, "85", "lossy WebP quality", true, false,
       [](RenderParams& p, const std::string& v, const Limits&) { p.webp_quality = parse_int("webp_quality", v, 1, 100); },
       [](const RenderParams& p) {
         return p.format == ImageFormat::webp && !p.webp_lossless ? std::optional<std::string>(std::to_string(p.webp_quality))
                                                                  : std::nullopt;
       }});
  add({"webp_lossless", Kind::flag, 0, 0, {"1", "0"}, "0", "1: lossless WebP (slower, larger, exact)", true, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "1" || v == "true") p.webp_lossless = true;
         else if (v == "0" || v == "false") p.webp_lossless = false;
         else throw bad_request("parameter 'webp_lossless' must be 1 or 0, got " + quote(v));
       },
       [](const RenderParams& p) {
         return p.format == ImageFormat::webp && p.webp_lossless ? std::optional<std::string>("1") : std::nullopt;
       }});
  add({"tonemap", Kind::choice, 0, 0, {"aces", "pbr-neutral", "linear"}, "pbr-neutral",
       "the tone mapper: Khronos PBR Neutral (base colours below 0.76 shown as picked), ACES filmic (Hill's fit), or none", false, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "aces") p.tonemap = Tonemap::aces;
         else if (v == "pbr-neutral" || v == "neutral" || v == "khronos-pbr-neutral") p.tonemap = Tonemap::pbr_neutral;
         else if (v == "linear" || v == "none") p.tonemap = Tonemap::linear;
         else throw bad_request("parameter 'tonemap' must be aces, pbr-neutral or linear, got " + quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.tonemap)); }});
  add({"stage", Kind::choice, 0, 0, {"auto", "floor", "shadow-catcher", "reflective-floor", "none"}, "auto",
       "the stage under the scene: a floor that receives shadows and AO, only their darkening over the backdrop "
       "(shadow-catcher; transparent elsewhere in PNG and EXR), a glossy floor that mirrors the scene (reflective-floor, "
       "of floor_roughness), or nothing; auto: a floor unless the scene has its own",
       false, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "auto") p.stage = StageKind::automatic;
         else if (v == "floor") p.stage = StageKind::floor;
         else if (v == "shadow-catcher") p.stage = StageKind::shadow_catcher;
         else if (v == "reflective-floor") p.stage = StageKind::reflective_floor;
         else if (v == "none") p.stage = StageKind::none;
         else throw bad_request("parameter 'stage' must be auto, floor, shadow-catcher, reflective-floor or none, got " + quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.stage)); }});
  add({"lights", Kind::choice, 0, 0, {"auto", "studio", "scene", "none"}, "auto",
       "what lights the scene besides the environment: its own punctual lights (scene), the studio's three-point rig "
       "(studio), or none; auto: the scene's, else the rig when env=studio (a request's own environment lights a scene "
       "without lights alone)",
       false, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "auto") p.lights = LightRig::automatic;
         else if (v == "studio") p.lights = LightRig::studio;
         else if (v == "scene") p.lights = LightRig::scene;
         else if (v == "none") p.lights = LightRig::none;
         else throw bad_request("parameter 'lights' must be auto, studio, scene or none, got " + quote(v));
       },
       [](const RenderParams& p) { return std::optional<std::string>(to_string(p.lights)); }});
  add({"floor_roughness", Kind::number, 0, 1, {}, "0.2",
       "stage=reflective-floor: the floor's GGX roughness, which also sets how its reflection blurs (0: a mirror)", false, true,
       [](RenderParams& p, const std::string& v, const Limits&) { p.floor_roughness = parse_float("floor_roughness", v, 0.0f, 1.0f); },
       [](const RenderParams& p) { return std::optional<std::string>(number_text(p.floor_roughness)); }});
  // The studio sweep's two colours (background=studio, the stage): linear albedos, not light.
  for (auto [name, member, fallback, help] :
       {std::tuple{"floor_color", &RenderParams::floor_color, "0.8,0.8,0.8", "the stage's albedo, linear r,g,b from 0 to 1"},
        std::tuple{"backdrop_color", &RenderParams::backdrop_color, "0.35,0.35,0.36",
                   "background=studio: the sweep's albedo at its top, linear r,g,b from 0 to 1 (at the horizon it is floor_color)"}}) {
    const std::string n = name;
    add({n, Kind::vec3, 0, 1, {}, fallback, help, true, true,
         [n, member](RenderParams& p, const std::string& v, const Limits&) {
           auto c = parse_vec3(n, v);
           for (float x : c)
             if (!(x >= 0.0f && x <= 1.0f)) throw bad_request("parameter '" + n + "' must be three numbers from 0 to 1, got " + quote(v));
           p.*member = c;
         },
         [member](const RenderParams& p) { return std::optional<std::string>(vec3_string(p.*member)); }});
  }
  add({"exposure", Kind::number, kMinExposure, kMaxExposure, {}, "auto",
       "a multiplier applied before tone mapping; auto: one over the light an upward face receives (E / pi: the "
       "environment's and the lights' where the scene stands), so that under pbr-neutral a base colour facing up is shown as picked",
       false, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "auto") p.exposure.reset();
         else p.exposure = parse_float("exposure", v, kMinExposure, kMaxExposure);
       },
       [](const RenderParams& p) { return p.exposure ? std::optional<std::string>(number_text(*p.exposure)) : std::nullopt; }});
  add({"camera", Kind::integer, 0, 1 << 20, {}, "", "index of a glTF camera", false, false,
       [](RenderParams& p, const std::string& v, const Limits&) { p.camera = parse_int("camera", v, 0, 1 << 20); },
       [](const RenderParams& p) { return p.camera ? std::optional<std::string>(std::to_string(*p.camera)) : std::nullopt; }});
  auto vec3 = [&](const char* name, std::optional<std::array<float, 3>> RenderParams::*member, const char* help) {
    add({name, Kind::vec3, -kMaxCoordinate, kMaxCoordinate, {}, "", help, false, false,
         [name, member](RenderParams& p, const std::string& v, const Limits&) { p.*member = parse_vec3(name, v); },
         [member](const RenderParams& p) { return p.*member ? std::optional<std::string>(vec3_string(*(p.*member))) : std::nullopt; }});
  };
  vec3("eye", &RenderParams::eye, "a look-at camera's position, x,y,z meters; without a camera the scene's bounds are framed");
  vec3("target", &RenderParams::target, "the point the look-at camera looks at, x,y,z");
  vec3("up", &RenderParams::up, "the look-at camera's up direction, x,y,z (default 0,1,0)");
  add({"yfov", Kind::number, kMinYfovDegrees, kMaxYfovDegrees, {}, "40", "vertical field of view, degrees", false, false,
       [](RenderParams& p, const std::string& v, const Limits&) { p.yfov_degrees = parse_float("yfov", v, kMinYfovDegrees, kMaxYfovDegrees); },
       [](const RenderParams& p) { return p.yfov_degrees ? std::optional<std::string>(number_text(*p.yfov_degrees)) : std::nullopt; }});
  add({"fit", Kind::choice, 0, 0, {"box", "sphere"}, "box",
       "without eye or camera, how far the default view stands: the bounds' projected corners fill 90% of the frame's "
       "limiting side (box), or the bounds' sphere fits in it (sphere)",
       true, true,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v == "box") p.fit_sphere = false;
         else if (v == "sphere") p.fit_sphere = true;
         else throw bad_request("parameter 'fit' must be box or sphere, got " + quote(v));
       },
       [](const RenderParams& p) { return p.fit_sphere ? std::optional<std::string>("sphere") : std::nullopt; }});
  add({"scene", Kind::text, 0, 0, {}, "", "the id of a stored scene (POST /v1/scenes) instead of a body; default is the embedded scene",
       true, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v.empty()) throw bad_request("parameter 'scene' is empty; give an id from POST /v1/scenes");
         p.scene = v;
       },
       [](const RenderParams& p) { return p.scene.empty() ? std::nullopt : std::optional<std::string>(p.scene); }});
  add({"variant", Kind::text, 0, 0, {}, "", "a KHR_materials_variants name of the scene", true, false,
       [](RenderParams& p, const std::string& v, const Limits&) {
         if (v.empty()) throw bad_request("parameter 'variant' is empty; give a KHR_materials_variants name");
         p.variant = v;
       },
       [](const RenderParams& p) { return p.variant.empty() ? std::nullopt : std::optional<std::string>(p.variant); }});
  return o;
}
}  // namespace

const std::vector<OptionSpec>& render_options() {
  static const std::vector<OptionSpec> options = make_options();
  return options;
}

const OptionSpec* find_option(const std::string& name) {
  for (auto& o : render_options())
    if (o.name == name) return &o;
  return nullptr;
}

std::string option_names() {
  std::vector<std::string> n;
  for (auto& o : render_options()) n.push_back(o.name);
  return join(n);
}

double OptionSpec::upper(const Limits& limits) const {
  return name == "width" ? limits.max_width : name == "height" ? limits.max_height : max;
}

std::string OptionSpec::range(const Limits& limits) const {
  switch (kind) {
    case Kind::integer: {
      return format_number(min) + ".." + format_number(upper(limits));
    }
    case Kind::number: return format_number(min) + ".." + format_number(max);
    case Kind::vec3: return "x,y,z each in " + format_number(min) + ".." + format_number(max);
    case Kind::choice:
    case Kind::flag: return join(choices, "|");
    case Kind::list: return "comma list of " + join(choices, "|");
    case Kind::text: return "text";
    case Kind::map: return "comma list of NAME:VALUE";
  }
  return "";
}

std::string options_usage() {
  std::string out, line = "      ";
  for (auto& o : render_options()) {
    if (o.stream_only) continue;
    std::string item = o.kind == Kind::flag ? "[--" + o.name + "]"
                       : o.kind == Kind::choice ? "[--" + o.name + " " + join(o.choices, "|") + "]"
                       : o.kind == Kind::vec3   ? "[--" + o.name + " x,y,z]"
                       : o.kind == Kind::list   ? "[--" + o.name + " " + o.choices[0] + "," + o.choices[1] + ",...]"
                       : o.kind == Kind::text   ? "[--" + o.name + " NAME]"
                       : o.kind == Kind::map    ? "[--" + o.name + " NAME:VALUE,...]"
                                                : "[--" + o.name + " N]";
    if (line.size() + item.size() > 100) out += line + "\n", line = "      ";
    line += " " + item;
  }
  return out + line + "\n";
}

}  // namespace showroom::protocol
