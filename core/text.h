#pragma once
// Text that reaches a response (problem details, JSON) from untrusted bytes. A client's bytes are
// never echoed raw: nlohmann's dump() throws on invalid UTF-8, and a NUL cuts a C string short.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace showroom {

// `raw` made safe to quote: valid UTF-8 other than control characters is kept; control
// characters, backslashes and bytes that are not UTF-8 become \xNN; beyond `max_bytes` of input
// the rest is cut and "..." appended.
std::string printable(std::string_view raw, size_t max_bytes = 160);
// printable() between single quotes, as error details quote a client's value.
std::string quote(std::string_view raw, size_t max_bytes = 160);
// Text we composed (a detail that already quotes its inputs, a library's message) made valid:
// control characters and bytes that are not UTF-8 become \xNN, backslashes stay; 4 KiB at most.
std::string safe_text(std::string_view text);
bool valid_utf8(std::string_view s);

// JSON text that cannot throw: strings that are not UTF-8 (a glTF node name, say) are dumped
// with U+FFFD in place of the bad bytes.
std::string json_text(const nlohmann::json& j, int indent = -1);

}  // namespace showroom
