#pragma once
// The ladder's wire forms: the JSON of GET /v1/ladder and showroom-ladder, and its chart (SVG:
// error against GPU ms, one point per rung, the Pareto front drawn).
#include <string>

#include <nlohmann/json.hpp>

#include "core/ladder.h"

namespace showroom::protocol {

nlohmann::json ladder_json(const LadderResult& l);
std::string ladder_svg(const LadderResult& l);

}  // namespace showroom::protocol
