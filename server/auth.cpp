#include "auth.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "scene_store.h"  // content_hash

namespace showroom::server {

const char* to_string(Role r) {
  switch (r) {
    case Role::metrics: return "metrics";
    case Role::render: return "render";
    case Role::upload: return "upload";
    case Role::admin: return "admin";
  }
  return "render";
}

Auth Auth::from_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the token file " + path);
  Auth a;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::string token, role, extra;
    if (!(words >> token)) continue;
    words >> role >> extra;
    if (!extra.empty()) throw std::runtime_error(path + ":" + std::to_string(n) + ": a line is a token and a role");
    Token t{token, content_hash({{"token", std::string_view(token)}}), Role::render};
    if (role == "metrics") t.role = Role::metrics;
    else if (role == "upload") t.role = Role::upload;
    else if (role == "admin") t.role = Role::admin;
    else if (!role.empty() && role != "render")
      throw std::runtime_error(path + ":" + std::to_string(n) + ": the role must be metrics, render, upload or admin");
    if (token.size() < 16) throw std::runtime_error(path + ":" + std::to_string(n) + ": a token needs 16 characters or more");
    a.tokens_.push_back(std::move(t));
  }
  if (a.tokens_.empty()) throw std::runtime_error("the token file " + path + " holds no token");
  return a;
}

std::optional<Principal> Auth::authenticate(std::string_view authorization) const {
  if (!enabled()) return Principal{"", Role::admin, true};
  constexpr std::string_view scheme = "Bearer ";
  if (authorization.size() <= scheme.size()) return std::nullopt;
  for (size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower((unsigned char)authorization[i]) != std::tolower((unsigned char)scheme[i])) return std::nullopt;
  std::string_view given = authorization.substr(scheme.size());
  std::optional<Principal> found;
  for (const Token& t : tokens_) {
    // Constant time in the position of the first difference; every token is compared.
    unsigned diff = unsigned(t.secret.size() ^ given.size());
    for (size_t i = 0; i < t.secret.size(); ++i) diff |= unsigned((unsigned char)t.secret[i] ^ (unsigned char)(i < given.size() ? given[i] : 0));
    if (diff == 0) found = Principal{t.tenant, t.role, t.role == Role::admin};
  }
  return found;
}

}  // namespace showroom::server
