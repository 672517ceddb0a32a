// The effect registry: one line per effect. Each effect's file defines make_<name>().
#include "effects/effect.h"

#include "core/errors.h"

#define SHOWROOM_EFFECTS(X) \
  X(none)

namespace showroom::effects {

#define DECLARE(name) std::unique_ptr<Effect> make_##name(const EffectDevice& device);
SHOWROOM_EFFECTS(DECLARE)
#undef DECLARE

std::vector<std::unique_ptr<Effect>> create_effects(const EffectDevice& device) {
  std::vector<std::unique_ptr<Effect>> out;
#define MAKE(name) out.push_back(make_##name(device));
  SHOWROOM_EFFECTS(MAKE)
#undef MAKE
  return out;
}

const Rung* EffectInfo::rung(const std::string& name) const {
  for (auto& r : rungs)
    if (r.name == name) return &r;
  return nullptr;
}

void add_stage(const std::vector<std::unique_ptr<Effect>>& effects, Stage stage, EffectFrame& frame,
               std::vector<EffectRun>& report) {
  for (auto& e : effects) {
    const EffectInfo& info = e->info();
    if (info.stage != stage) continue;
    EffectRun run{info.name, false, "", ""};
    auto it = frame.settings.effects.find(info.name);
    const EffectSettings* s = it == frame.settings.effects.end() ? nullptr : &it->second;
    const Rung* rung = info.rung(s && !s->rung.empty() ? s->rung : info.default_rung);
    if (s && !s->enabled) {
      run.why = "off: the request turned it off";
    } else if (!rung) {
      throw invalid_input("effect " + info.name + " has no rung " + quote(s ? s->rung : info.default_rung));
    } else if (!e->called_for(frame)) {
      run.why = "off: nothing in this frame calls for it";
    } else {
      e->add(frame, *rung);
      run.added = true;
      run.rung = rung->name;
      run.why = "on at " + rung->name;
    }
    report.push_back(std::move(run));
  }
}

}  // namespace showroom::effects
