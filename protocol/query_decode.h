#pragma once
// The wire's text, decoded strictly (protocol/query_decode.cpp): percent-decoding and numbers
// that are exactly decimal (no hex, no spaces, no inf or nan), checked against their range after
// conversion to the type the renderer uses. Internal to protocol/: the option table and the
// parsers of stream messages and material overrides use them.
#include <array>
#include <string>
#include <vector>

namespace showroom::protocol {

std::string format_number(double d);
std::string percent_decode(const std::string& s);
// Strict decimal: [-]digits[.digits][(e|E)[+|-]digits], or [-].digits.
bool decimal_syntax(const std::string& v);
double parse_number(const std::string& name, const std::string& v);
// A float parameter in [lo, hi], checked after conversion to float.
float parse_float(const std::string& name, const std::string& v, double lo, double hi);
int parse_int(const std::string& name, const std::string& v, long lo, long hi);
std::array<float, 3> parse_vec3(const std::string& name, const std::string& v);
// The shortest text that parses back to the same float.
std::string shortest(float f);
std::string vec3_string(const std::array<float, 3>& v);  // x,y,z, each shortest
std::string join(const std::vector<std::string>& v, const char* sep = ", ");

}  // namespace showroom::protocol
