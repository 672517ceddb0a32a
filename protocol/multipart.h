#pragma once
#include <string>

#include "scene/bundle.h"

namespace showroom::protocol {
// Parses a multipart/form-data body (RFC 7578) into a bundle: each part's filename (or its
// field name) becomes a bundle path. Throws Problem (400) for a malformed body.
scene::Bundle parse_multipart(const std::string& content_type, const std::string& body);
}  // namespace showroom::protocol
