// The effect registry: one line per effect. Each effect's file defines make_<name>().
#include "effects/effect.h"
#include "gpu_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/errors.h"

#define SHOWROOM_EFFECTS(X) \
  X(ao)                   \
  X(bounce)               \
  X(shadows)              \
  X(specular) /* before probes: their capture is lit with its lobe */ \
  X(probes)   /* before ibl, which reflects them */ \
  X(ibl)                  \
  X(sss)      /* after lighting: the diffuse light */ \
  X(floor_reflection)     \
  X(pathtrace) /* after the effects on light, which its frame replaces; before glow and bloom */ \
  X(glow)                 \
  X(bloom)                \
  X(none)                 \
  X(aa) /* last: it accumulates what every other post effect made */

namespace showroom::effects {

#define DECLARE(name) std::unique_ptr<Effect> make_##name(const EffectDevice& device);
SHOWROOM_EFFECTS(DECLARE)
#undef DECLARE

std::vector<std::unique_ptr<Effect>> create_effects(const EffectDevice& device) {
  std::vector<std::unique_ptr<Effect>> out;
#define MAKE(name) out.push_back(make_##name(device));
  SHOWROOM_EFFECTS(MAKE)
#undef MAKE
  std::vector<const EffectInfo*> infos;
  for (auto& e : out) infos.push_back(&e->info());
  check_blackboard(infos);
  return out;
}

namespace {
bool key_matches(const std::string& declared, const std::string& key) {
  if (!declared.empty() && declared.back() == '*') return key.compare(0, declared.size() - 1, declared, 0, declared.size() - 1) == 0;
  return declared == key;
}
bool declared(const std::vector<std::string>& keys, const std::string& key) {
  return std::any_of(keys.begin(), keys.end(), [&](const std::string& d) { return key_matches(d, key); });
}
// Every stage a rung of the effect may run at.
std::vector<Stage> stages_of(const EffectInfo& info) {
  std::vector<Stage> s{info.stage};
  for (auto& r : info.rungs)
    if (r.stage && std::find(s.begin(), s.end(), *r.stage) == s.end()) s.push_back(*r.stage);
  return s;
}
}  // namespace

void check_blackboard(const std::vector<const EffectInfo*>& effects) {
  // What the render path writes before each stage (renderer.cpp); the G-buffer's coat and sheen
  // only when it has them, so those are optional reads.
  auto render_path = [](Stage s) {
    std::vector<std::string> k{"gbuffer.depth", "gbuffer.albedo", "gbuffer.normal", "gbuffer.material", "gbuffer.emission"};
    if (s >= Stage::after_lighting) k.insert(k.end(), {"lighting.diffuse", "lighting.specular"});
    if (s >= Stage::post) k.push_back("hdr");
    if (s >= Stage::display) k.push_back("display");
    return k;
  };
  for (size_t i = 0; i < effects.size(); ++i)
    for (Stage stage : stages_of(*effects[i]))
      for (const std::string& key : effects[i]->reads) {
        bool written = declared(render_path(stage), key);
        for (size_t j = 0; j < effects.size() && !written; ++j)
          for (Stage s : stages_of(*effects[j]))
            if (s < stage || (s == stage && j < i)) written = written || declared(effects[j]->writes, key);
        if (!written)
          throw std::logic_error("effect " + effects[i]->name + " reads " + key +
                                 ", which neither the render path nor an effect before it writes (registry.cpp's order)");
      }
}

const Rung* EffectInfo::rung(const std::string& name) const {
  for (auto& r : rungs)
    if (r.name == name) return &r;
  return nullptr;
}

std::string EffectInfo::rung_names() const {
  std::string out;
  for (auto& r : rungs) out += (out.empty() ? "" : ", ") + r.name;
  return out;
}

const Effect& find_effect(const std::vector<std::unique_ptr<Effect>>& effects, const std::string& name) {
  std::string known;
  for (auto& e : effects) {
    if (e->info().name == name) return *e;
    known += (known.empty() ? "" : ", ") + e->info().name;
  }
  throw invalid_input("unknown effect " + quote(name) + "; the effects are: " + known);
}

double effect_gpu_ms(const std::vector<PassTiming>& passes, const EffectInfo& info, bool* ran, bool with_cpu) {
  const std::string& effect = info.name;
  double ms = 0;
  bool any = false;
  for (auto& p : passes) {
    if (p.cpu && !with_cpu) continue;  // GPU time only
    if (p.name.size() > effect.size() && p.name.compare(0, effect.size(), effect) == 0 && p.name[effect.size()] == '.')
      ms += p.gpu_ms, any = true;
    else if (std::find(info.measured_passes.begin(), info.measured_passes.end(), p.name) != info.measured_passes.end() ||
             (!info.measured_passes.empty() && info.measured_passes[0] == "*"))
      ms += p.gpu_ms, any = true;
  }
  if (ran) *ran = any;
  return ms;
}

void validate(const std::vector<std::unique_ptr<Effect>>& effects, const FrameSettings& settings) {
  for (auto& [name, s] : settings.effects) {
    const EffectInfo& info = find_effect(effects, name).info();
    if (!s.rung.empty() && !info.rung(s.rung))
      throw invalid_input("effect " + name + " has no rung " + quote(s.rung) + "; its rungs: " + info.rung_names() + ", or off");
  }
}

const Rung* chosen_rung(const EffectInfo& info, const FrameSettings& settings, std::string* why) {
  auto it = settings.effects.find(info.name);
  const EffectSettings* s = it == settings.effects.end() ? nullptr : &it->second;
  if (s && !s->enabled) {
    *why = s->why.empty() ? "off: the request turned it off" : s->why;
    return nullptr;
  }
  if (s && !s->rung.empty()) {
    *why = s->why.empty() ? "the request asked for " + s->rung : s->why;
    return info.rung(s->rung);
  }
  auto preset = info.presets.find(settings.quality);
  if (preset == info.presets.end()) {
    *why = std::string("off: quality=") + to_string(settings.quality) + " does not turn it on";
    return nullptr;
  }
  *why = std::string("quality=") + to_string(settings.quality) + " picks " + preset->second;
  return info.rung(preset->second);
}

bool box_in_view(glm::vec3 lo, glm::vec3 hi, const glm::mat4& view_proj) {
  int outside[5] = {0, 0, 0, 0, 0};
  for (int i = 0; i < 8; ++i) {
    glm::vec4 c = view_proj * glm::vec4(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z, 1.0f);
    outside[0] += c.x < -c.w, outside[1] += c.x > c.w, outside[2] += c.y < -c.w, outside[3] += c.y > c.w;
    outside[4] += c.w <= 0.0f;
  }
  for (int k : outside)
    if (k == 8) return false;
  return true;
}

size_t opaque_draws_in_view(const passes::FrameSetup& f, const std::function<bool(uint32_t material)>& wanted) {
  if (!f.gpu) return 0;
  const glm::mat4 view_proj = f.view.proj * f.view.view;
  size_t n = 0;
  for (uint32_t i : f.opaque_draws) {
    const scene::Draw& d = f.gpu->scene().draws[i];
    n += wanted(f.draw_material[i]) && box_in_view(d.bounds_min, d.bounds_max, view_proj);
  }
  return n;
}

VkRect2D pixel_rect(glm::vec2 lo, glm::vec2 hi, uint32_t w, uint32_t h) {
  auto px = [](float v, uint32_t most) { return int32_t(std::clamp(v, 0.0f, float(most))); };  // NaN: 0
  int32_t ax = px(std::floor(lo.x), w), ay = px(std::floor(lo.y), h), bx = px(std::ceil(hi.x), w), by = px(std::ceil(hi.y), h);
  return {{ax, ay}, {uint32_t(std::max(0, bx - ax)), uint32_t(std::max(0, by - ay))}};
}

double effect_param(const FrameSettings& settings, const std::string& effect, const std::string& name, double fallback) {
  auto it = settings.effects.find(effect);
  if (it == settings.effects.end()) return fallback;
  auto p = it->second.params.find(name);
  return p == it->second.params.end() ? fallback : p->second;
}

double effect_param(const FrameSettings& settings, const EffectParam& param, double computed) {
  double fallback = std::isnan(param.fallback) ? computed : param.fallback;
  if (std::isnan(fallback)) throw std::logic_error(std::string("effect parameter ") + param.name + " has no value to fall back on");
  return effect_param(settings, param.effect, param.key, fallback);
}

namespace {
Stage rung_stage(const EffectInfo& info, const Rung* rung) { return rung && rung->stage ? *rung->stage : info.stage; }
}  // namespace

bool stage_called_for(const std::vector<std::unique_ptr<Effect>>& effects, Stage stage, const EffectFrame& frame) {
  for (auto& e : effects) {
    std::string why;
    const Rung* rung = chosen_rung(e->info(), frame.settings, &why);
    if (rung && rung_stage(e->info(), rung) == stage && e->called_for_at(frame, *rung)) return true;
  }
  return false;
}

bool read_elsewhere(const EffectFrame& frame, const std::string& key, const std::string& asker) {
  if (!frame.effects) throw std::logic_error("read_elsewhere: the frame has no registry");
  for (auto& e : *frame.effects) {
    const EffectInfo& info = e->info();
    if (info.name == asker || !(declared(info.reads, key) || declared(info.optional_reads, key))) continue;
    std::string why;
    const Rung* rung = chosen_rung(info, frame.settings, &why);
    if (rung && e->called_for_at(frame, *rung)) return true;
  }
  return false;
}

void add_stage(const std::vector<std::unique_ptr<Effect>>& effects, Stage stage, EffectFrame& frame,
               std::vector<EffectRun>& report) {
  for (auto& e : effects) {
    const EffectInfo& info = e->info();
    std::string why;
    const Rung* rung = chosen_rung(info, frame.settings, &why);
    if (rung_stage(info, rung) != stage) continue;
    EffectRun run{info.name, false, "", "", {}};
    if (!rung) {
      run.why = why;
    } else if (!e->called_for_at(frame, *rung)) {
      run.why = e->why_not_at(frame, *rung);
    } else {
      frame.note.clear();
      frame.facts.clear();
      frame.pass_facts.clear();
      const Blackboard before = frame.board;
      e->add(frame, *rung);
      // What it wrote it declared (EffectInfo::writes): the next effect's order check relies on it.
      for (auto& [key, id] : frame.board)
        if (auto it = before.find(key); (it == before.end() || it->second != id) && !declared(info.writes, key))
          throw std::logic_error("effect " + info.name + " wrote blackboard key " + key + " without declaring it");
        else if (it == before.end())  // the lighting's shaders read an input only where one was left
          frame.setup.constants.inputs.x |= int32_t(passes::lighting_input_bit(key));
      run.facts = std::move(frame.facts);
      run.pass_facts = std::move(frame.pass_facts);
      run.added = true;
      run.rung = rung->name;
      run.why = "on at " + rung->name + " (" + why + (frame.note.empty() ? "" : "; " + frame.note) + ")";
    }
    report.push_back(std::move(run));
  }
}

}  // namespace showroom::effects
