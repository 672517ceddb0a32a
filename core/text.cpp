#include "core/text.h"

#include <cstdio>

namespace showroom {

namespace {
// Length of the UTF-8 sequence starting at s[i], or 0 when it is not a well-formed one
// (overlong forms, surrogates and code points above U+10FFFF are not).
size_t utf8_length(std::string_view s, size_t i) {
  auto byte = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
  unsigned char c = byte(i);
  if (c < 0x80) return 1;
  size_t n = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 ? 2 : 0;
  if (n == 0 || c > 0xF4 || i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k)
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  unsigned char d = byte(i + 1);
  if (c == 0xE0 && d < 0xA0) return 0;  // overlong
  if (c == 0xED && d >= 0xA0) return 0;  // UTF-16 surrogates
  if (c == 0xF0 && d < 0x90) return 0;  // overlong
  if (c == 0xF4 && d >= 0x90) return 0;  // above U+10FFFF
  return n;
}
}  // namespace

bool valid_utf8(std::string_view s) {
  for (size_t i = 0; i < s.size();) {
    size_t n = utf8_length(s, i);
    if (!n) return false;
    i += n;
  }
  return true;
}

namespace {
std::string escape(std::string_view raw, size_t max_bytes, bool backslash) {
  std::string out;
  size_t end = std::min(raw.size(), max_bytes);
  for (size_t i = 0; i < end;) {
    unsigned char c = static_cast<unsigned char>(raw[i]);
    size_t n = utf8_length(raw, i);
    // C1 controls are U+0080..U+009F: 0xC2 0x80..0x9F.
    bool control = c < 0x20 || c == 0x7F || (backslash && c == '\\') ||
                   (n == 2 && c == 0xC2 && static_cast<unsigned char>(raw[i + 1]) < 0xA0);
    if (n == 0 || control || i + n > end) {
      char esc[5];
      std::snprintf(esc, sizeof esc, "\\x%02X", c);
      out += esc;
      ++i;
    } else {
      out.append(raw.substr(i, n));
      i += n;
    }
  }
  if (raw.size() > end) out += "...";
  return out;
}
}  // namespace

std::string printable(std::string_view raw, size_t max_bytes) { return escape(raw, max_bytes, true); }
std::string safe_text(std::string_view text) { return escape(text, 4096, false); }

std::string quote(std::string_view raw, size_t max_bytes) { return "'" + printable(raw, max_bytes) + "'"; }

std::string json_text(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace showroom
