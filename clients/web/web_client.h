#pragma once
#include <string>

namespace showroom {
// The browser configurator (clients/web/index.html), embedded at build time and served at /.
const std::string& web_client_html();
}  // namespace showroom
