#pragma once
// Optional bearer-token authentication (--auth-token-file): one token per line with an optional
// role. metrics: scrape GET /metrics; render: render and stream stored scenes; upload: also create scenes and environments and
// delete its own; admin: also see, list and delete any tenant's and read the admin endpoints.
// Without a token file every client is an admin of one shared tenant (and the daemon binds to
// loopback unless --host is given).
#include <map>
#include <optional>
#include <string_view>
#include <string>
#include <vector>

namespace showroom::server {

// metrics: GET /metrics only (a Prometheus scraper); each role may do what the ones below it may.
enum class Role { metrics = 0, render = 1, upload = 2, admin = 3 };
const char* to_string(Role r);

// Who is asking. tenant: whose scenes it sees (the SHA-1 of its token). Tenancy holds for every
// role; only without authentication does one principal see every scene.
// An admin (and, without authentication, everyone) sees, lists and deletes every tenant's scenes
// and environments; the stores' per-tenant quotas do not apply to it.
struct Principal {
  std::string tenant;
  Role role = Role::admin;
  bool all_tenants = false;
  bool sees_all() const { return all_tenants; }
  bool may(Role needed) const { return int(role) >= int(needed); }
};

// What a full store gives up so that no tenant can lock the others out: the oldest evictable item
// (`oldest_of(tenant)`, null when it has none) of the tenant that holds the most (`held`: items
// per tenant), the uploader's own when it holds as many. Null when nothing can go.
template <class Oldest>
const std::string* fair_victim(const std::map<std::string, size_t>& held, const std::string& uploader, Oldest oldest_of) {
  const std::string* victim = nullptr;
  size_t most = 0;
  for (auto& [tenant, n] : held)
    if (const std::string* v = oldest_of(tenant); v && (n > most || (n == most && tenant == uploader))) victim = v, most = n;
  return victim;
}

// A tenant as listings show it to an admin: the first 12 hex digits of its token's hash.
inline std::string tenant_label(const std::string& tenant) { return tenant.empty() ? "(no authentication)" : tenant.substr(0, 12); }

class Auth {
 public:
  Auth() = default;  // no tokens: everyone is an admin
  // Reads FILE: lines "TOKEN [metrics|render|upload|admin]" (default render); '#' starts a comment.
  // Throws std::runtime_error naming the line at fault.
  static Auth from_file(const std::string& path);
  bool enabled() const { return !tokens_.empty(); }
  // The principal an Authorization header value names, or nothing (a 401). Compares in time
  // independent of where a token differs.
  std::optional<Principal> authenticate(std::string_view authorization) const;
  size_t token_count() const { return tokens_.size(); }

 private:
  struct Token {
    std::string secret, tenant;
    Role role;
  };
  std::vector<Token> tokens_;
};

}  // namespace showroom::server
