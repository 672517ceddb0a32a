// Query decoding and strict numbers (query_decode.h), and the query string's split.
#include "query_decode.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "problem.h"
#include "render_params.h"

namespace showroom::protocol {

std::string format_number(double d) {
  std::ostringstream os;
  os << d;
  return os.str();
}
namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%') {
      if (i + 2 >= s.size() || hex_value(s[i + 1]) < 0 || hex_value(s[i + 2]) < 0)
        throw bad_request("malformed percent-encoding in the query string");
      out += char(hex_value(s[i + 1]) * 16 + hex_value(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// Strict decimal: [-]digits[.digits][(e|E)[+|-]digits], or [-].digits. No hex, no spaces, no
// inf or nan, nothing after the number (strtod alone takes "0x40", " 64" and "1e39").
bool decimal_syntax(const std::string& v) {
  size_t i = 0, n = v.size();
  auto digits = [&] {
    size_t start = i;
    while (i < n && v[i] >= '0' && v[i] <= '9') ++i;
    return i - start;
  };
  if (i < n && v[i] == '-') ++i;
  size_t whole = digits(), frac = 0;
  if (i < n && v[i] == '.') ++i, frac = digits();
  if (whole + frac == 0) return false;
  if (i < n && (v[i] == 'e' || v[i] == 'E')) {
    ++i;
    if (i < n && (v[i] == '+' || v[i] == '-')) ++i;
    if (!digits()) return false;
  }
  return i == n;
}

double parse_number(const std::string& name, const std::string& v) {
  if (v.empty()) throw bad_request("parameter " + quote(name) + " is empty; give a number");
  if (!decimal_syntax(v))
    throw bad_request("parameter " + quote(name) + " must be a decimal number, got " + quote(v));
  errno = 0;
  double d = std::strtod(v.c_str(), nullptr);
  if (errno == ERANGE || !std::isfinite(d)) throw bad_request("parameter " + quote(name) + " is out of range, got " + quote(v));
  return d;
}

// A float parameter in [lo, hi], checked after conversion to float, the type the renderer uses.
float parse_float(const std::string& name, const std::string& v, double lo, double hi) {
  // The range is checked on the number as written, before it is rounded to a float: 1e30 rounds
  // up to 1.0000000150e30 and 1e-9 down to 9.99999972e-10, and were refused at their own bounds.
  double d = parse_number(name, v);
  if (!std::isfinite(d) || d < lo || d > hi)
    throw bad_request("parameter " + quote(name) + " must be in [" + format_number(lo) + ", " + format_number(hi) + "], got " +
                      quote(v));
  return float(d);
}

int parse_int(const std::string& name, const std::string& v, long lo, long hi) {
  bool digits = !v.empty() && std::all_of(v.begin() + (v[0] == '-' ? 1 : 0), v.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || v == "-") throw bad_request("parameter " + quote(name) + " must be a decimal integer, got " + quote(v));
  if (v.size() > 12) throw bad_request("parameter " + quote(name) + " is out of range, got " + quote(v));
  long long d = std::stoll(v);
  if (d < lo || d > hi)
    throw bad_request("parameter " + quote(name) + " must be between " + std::to_string(lo) + " and " + std::to_string(hi) +
                      ", got " + quote(v));
  return int(d);
}

std::array<float, 3> parse_vec3(const std::string& name, const std::string& v) {
  if (std::count(v.begin(), v.end(), ',') != 2)
    throw bad_request("parameter " + quote(name) + " must be three comma-separated numbers like 1,2,3, got " + quote(v));
  std::array<float, 3> out{};
  std::stringstream ss(v);
  std::string part;
  for (int i = 0; i < 3; ++i) {
    std::getline(ss, part, ',');
    out[i] = parse_float(name, part, -kMaxCoordinate, kMaxCoordinate);
  }
  return out;
}

// The shortest text that parses back to the same float (std::to_chars), so that a client's
// to_query() -> the server's from_query() renders exactly the frame the client computed.
std::string shortest(float f) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, f);
  return std::string(buf, r.ptr);
}
std::string vec3_string(const std::array<float, 3>& v) { return shortest(v[0]) + ',' + shortest(v[1]) + ',' + shortest(v[2]); }

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (auto& x : v) out += (out.empty() ? "" : sep) + x;
  return out;
}

bool is_effect_token(const std::string& t) {
  return !t.empty() && t.size() <= 64 && std::all_of(t.begin(), t.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
  });
}

std::map<std::string, std::string> parse_query_string(const std::string& query) {
  std::map<std::string, std::string> out;
  std::stringstream ss(query);
  std::string item;
  while (std::getline(ss, item, '&')) {
    if (item.empty()) continue;
    auto eq = item.find('=');
    std::string key = percent_decode(item.substr(0, eq));
    std::string value = eq == std::string::npos ? "" : percent_decode(item.substr(eq + 1));
    if (!out.emplace(key, value).second) throw bad_request("parameter " + quote(key) + " is given twice");
  }
  return out;
}

}  // namespace showroom::protocol
