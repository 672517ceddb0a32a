#pragma once
// The request options, defined once (an effect's own parameters come from its declaration,
// renderer/effects/<effect>_params.h). One table feeds the query parser (and the 400's list of
// valid values), RenderParams::to_query, the CLI's flags and usage, the stream URL and stream
// messages, the OpenAPI document (/v1/openapi.json) and docs/api.md (a test compares).
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace showroom::protocol {

struct RenderParams;
struct Limits;

struct OptionSpec {
  enum class Kind { integer, number, vec3, choice, list, flag, text, map };  // map: NAME:VALUE,...
  std::string name;
  Kind kind;
  double min = 0, max = 0;            // integer and number: the range; vec3: each component's
  std::vector<std::string> choices;   // choice: one of them; list: a comma list of them
  std::string default_text;           // as the docs show it
  std::string help;
  bool stream_url = false;            // also a /v1/stream URL parameter
  bool stream_message = false;        // also a /v1/stream message key (a JSON string or number)
  // Parses the text of a query value into the params (throws Problem 400 naming the option).
  std::function<void(RenderParams&, const std::string&, const Limits&)> apply;
  // The query value these params give the option; nullopt: left out.
  std::function<std::optional<std::string>(const RenderParams&)> value;
  bool stream_only = false;  // a /v1/stream setting: not a /v1/render parameter, nor a CLI flag
  // The range as text ("1..4096"), with the limits a daemon runs with.
  std::string range(const Limits& limits) const;
  // The largest value: `max`, or for width and height the limits' (width and height say 0).
  double upper(const Limits& limits) const;
};

const std::vector<OptionSpec>& render_options();
const OptionSpec* find_option(const std::string& name);
// "width, height, format, ..." for error details.
std::string option_names();

// The CLI's usage lines for the options: "[--width N] [--format png|jpeg|exr] ...".
std::string options_usage();

// The OpenAPI 3.1 document of the daemon's HTTP API: routes, parameters (from the table),
// bodies and problem types.
nlohmann::json openapi_document(const Limits& limits);

}  // namespace showroom::protocol
