#pragma once
#include <string>

namespace showroom::protocol {

// docs/api.md: the routes, parameters, stream keys and problem types as Markdown, from the tables.
std::string api_reference_markdown();

}  // namespace showroom::protocol
