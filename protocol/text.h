#pragma once
// The renderer's text escaping, under the names the protocol code uses.
#include "core/text.h"

namespace showroom::protocol {
using showroom::json_text;
using showroom::printable;
using showroom::quote;
using showroom::safe_text;
using showroom::valid_utf8;
}  // namespace showroom::protocol
