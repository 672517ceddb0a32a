#pragma once
// Environments uploaded once (POST /v1/environments) and lit with many times (env=ID). Ids are
// content hashes (SHA-1 of the file), like scenes; the decoded image is prefiltered on the GPU at
// upload and kept there (renderer/environment/), the CPU copy is not kept. Tenancy as for
// scenes: an environment belongs to the tenants that uploaded it. "studio" and "none" are built
// in, seen by all, and cannot be deleted. A stream that renders with an environment holds it:
// DELETE answers 409 meanwhile. Lives on the render thread only: no locks.
#include <cstdint>
#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "auth.h"
#include "renderer.h"

namespace showroom::server {

class EnvironmentStore {
 public:
  struct Options {
    size_t max_environments = 16;  // each is tens of MB on the GPU
    // Per tenant (not for admins, nor without authentication); past it the tenant's own least
    // recently used environment goes. When the store is full, the least recently used one of the
    // tenant that holds the most goes: no tenant can lock the others out.
    size_t tenant_max_environments = 4;
  };
  EnvironmentStore() = default;
  explicit EnvironmentStore(Options o) : options_(o) {}
  struct Added {
    std::string id;
    bool created;
  };
  // Decodes (Radiance .hdr or OpenEXR, checked before and after decoding), prefilters and keeps.
  Added add(Renderer& renderer, const std::string& content_type, const std::string& bytes, const Principal& owner);
  // 404 for an id `who` does not see; built-in ids pass. A use: it becomes the most recently used.
  void check_visible(const std::string& id, const Principal& who) const;
  nlohmann::json info(const std::string& id, const Principal& who) const;
  nlohmann::json list(const Principal& who, Renderer& renderer) const;
  // 404 unseen, 405 built in, 409 while a stream renders with it.
  void remove(Renderer& renderer, const std::string& id, const Principal& who);
  // What each stream session renders with now (its last frame's env), by session.
  void use(uintptr_t session, const std::string& id) {
    in_use_[session] = id;
    if (auto it = entries_.find(id); it != entries_.end()) it->second.last_used = ++clock_;
  }
  void release(uintptr_t session) { in_use_.erase(session); }
  int streams_using(const std::string& id) const;

 private:
  struct Entry {
    uint32_t width = 0, height = 0;       // as uploaded
    uint64_t file_bytes = 0;
    double decode_ms = 0, prefilter_ms = 0;
    std::set<std::string> owners;
    mutable uint64_t last_used = 0;  // the store's clock at its last use
  };
  const Entry& visible(const std::string& id, const Principal& who) const;
  // The least recently used environment `tenant` holds that no stream renders with, or none.
  const std::string* oldest_of(const std::string& tenant) const;
  void drop(Renderer& renderer, const std::string& id, const std::string& tenant);
  Options options_;
  mutable uint64_t clock_ = 0;
  std::map<std::string, Entry> entries_;
  std::map<uintptr_t, std::string> in_use_;
};

bool is_builtin_environment(const std::string& id);

}  // namespace showroom::server
