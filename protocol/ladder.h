#pragma once
// The ladder's wire forms: the JSON of GET /v1/ladder and showroom-ladder, and its chart (SVG:
// error against GPU ms, one point per rung, the Pareto front drawn).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/ladder.h"

namespace showroom::protocol {

nlohmann::json ladder_json(const LadderResult& l);
std::string ladder_svg(const LadderResult& l);

// A rung's |rung - reference| as RGBA8 (width x height of the ladder): black 0, through red and
// yellow, white at `top`; ladder_heat_top is the largest max_abs of the rungs (the shared scale).
std::vector<uint8_t> ladder_heat_map(const LadderRung& r, float top);
float ladder_heat_top(const LadderResult& l);

}  // namespace showroom::protocol
