#pragma once
#include <chrono>
#include <list>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gpu_scene.h"
#include "renderer.h"
#include "auth.h"
#include "scene/bundle.h"
#include "scene/scene.h"

namespace showroom::server {

// Scenes uploaded once (POST /v1/scenes) and rendered many times. Ids are content hashes
// (SHA-1 of the decoded files), so the same upload twice is one scene. The decoded scene stays
// in memory; its GPU upload is made on first use and evicted least-recently-used when the
// resident total passes the GPU budget, except for scenes a streaming session pins. A tenant
// past its quota (count or bytes) drops its own least recently used scene; beyond `max_scenes`
// the least recently used unpinned scene of the tenant that holds the most goes: no tenant can
// lock the others out.
// Tenancy: a scene belongs to the tenants that uploaded it; others (but admins) do not see it,
// and for them it does not exist (404). A shared scene (the embedded default) is seen by all.
// Lives on the render thread only: no locks.
class SceneStore {
 public:
  struct Options {
    uint64_t gpu_budget_bytes = 2ull << 30;
    size_t max_scenes = 64;
    // Per tenant (not for admins, nor without authentication): the scenes it owns and their
    // decoded bytes. Past them its own least recently used scene goes to make room.
    size_t tenant_max_scenes = 16;
    uint64_t tenant_max_bytes = 1ull << 30;
  };
  explicit SceneStore(Options o) : options_(o) {}

  struct Added {
    std::string id;
    bool created;
  };
  // created: new to this tenant (the same bytes from another tenant are one scene, and saying
  // so would tell who uploaded what).
  Added add(scene::Scene scene, const std::string& content_hash, const Principal& owner);
  void add_shared(scene::Scene scene, const std::string& id);

  bool contains(const std::string& id) const { return entries_.count(id) != 0; }
  // Whether `who` sees the stored scene `id` (an owner, an admin, or a shared scene).
  bool sees(const std::string& id, const Principal& who) const;
  // One more owner of a stored scene (from the scene archive: it uploaded the same bytes elsewhere).
  void add_owner(const std::string& id, const std::string& tenant);
  bool resident_now(const std::string& id) const {
    auto it = entries_.find(id);
    return it != entries_.end() && it->second.gpu;
  }
  // These throw a 404 for an id the principal does not see.
  const scene::Scene& scene(const std::string& id, const Principal& who) const;
  // The same, kept alive for whoever holds it (a stream's picks, answered off the render thread).
  std::shared_ptr<const scene::Scene> shared_scene(const std::string& id, const Principal& who) const;
  // Uploads if needed (evicting others to stay in budget) and marks it most recently used.
  const GpuScene& resident(const std::string& id, Renderer& renderer, const Principal& who);
  // Drops `who`'s ownership (an admin's: every owner's); the scene goes with its last owner.
  void remove(const std::string& id, const Principal& who);
  // A stream session pins its scene: resident, and its tenant cannot delete it meanwhile.
  void pin(const std::string& id, const Principal& who);
  void unpin(const std::string& id, const Principal& who);
  int pins(const std::string& id, const Principal& who) const;  // who's pins
  // The sessions that would lose the scene if `who` removed it: every session's when `who` is its
  // last owner (or an admin), else who's own.
  int pins_lost_by_removal(const std::string& id, const Principal& who) const;

  nlohmann::json info(const std::string& id, const Principal& who) const;
  nlohmann::json list(const Principal& who) const;
  uint64_t resident_bytes() const;
  size_t resident_count() const;
  void clear() { entries_.clear(); lru_.clear(); }

 private:
  struct Entry {
    std::shared_ptr<const scene::Scene> scene;  // immutable once stored
    std::unique_ptr<GpuScene> gpu;  // destroyed before the scene it points into
    int pins = 0;                       // all tenants'
    std::map<std::string, int> pins_by;  // per tenant
    std::set<std::string> owners;       // tenants
    bool shared = false;
    std::list<std::string>::iterator lru;
    size_t uploads = 0;
    uint64_t bytes = 0;  // decoded: what the tenants' byte quota counts
  };
  // What `tenant` holds: its scenes and their bytes.
  std::pair<size_t, uint64_t> held_by(const std::string& tenant) const;
  // The least recently used scene `tenant` holds that no session pins, or none.
  const std::string* oldest_of(const std::string& tenant) const;
  void touch(Entry& e, const std::string& id);
  const Entry& visible(const std::string& id, const Principal& who) const;
  void erase(const std::string& id);
  void evict_for(uint64_t incoming, const std::string& keep);
  Options options_;
  std::map<std::string, Entry> entries_;
  std::list<std::string> lru_;  // front: most recently used
};

// SHA-1 hex of named byte strings, as scene ids; a bundle's files in path order.
std::string content_hash(const std::vector<std::pair<std::string_view, std::string_view>>& named_parts);
std::string content_hash(const scene::Bundle& bundle);

}  // namespace showroom::server
