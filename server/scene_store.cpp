#include "scene_store.h"

#include <boost/uuid/detail/sha1.hpp>
#include <cstdio>

#include "problem.h"

namespace showroom::server {

std::string content_hash(const scene::Bundle& bundle) {
  std::vector<std::pair<std::string_view, std::string_view>> parts;  // the map is sorted by path
  for (auto& [name, data] : bundle.files)
    parts.push_back({name, std::string_view(reinterpret_cast<const char*>(data.data()), data.size())});
  return content_hash(parts);
}

std::string content_hash(const std::vector<std::pair<std::string_view, std::string_view>>& named_parts) {
  boost::uuids::detail::sha1 h;
  for (auto& [name, bytes] : named_parts) {
    // Length-prefixed, so ("ab","c") and ("a","bc") differ.
    std::string head = std::to_string(name.size()) + ":" + std::string(name) + ":" + std::to_string(bytes.size()) + ":";
    h.process_bytes(head.data(), head.size());
    h.process_bytes(bytes.data(), bytes.size());
  }
  boost::uuids::detail::sha1::digest_type d;
  h.get_digest(d);
  char out[41];
  for (int i = 0; i < 5; ++i) std::snprintf(out + i * 8, 9, "%08x", d[i]);
  return std::string(out, 40);
}

namespace {
protocol::Problem no_such_scene(const std::string& id) {
  return protocol::Problem(404, "no-such-scene", "Unknown scene",
                           "no stored scene has id " + protocol::quote(id) + "; POST the scene to /v1/scenes first (it may have been evicted)");
}
}  // namespace

void SceneStore::add_shared(scene::Scene scene, const std::string& id) {
  add(std::move(scene), id, Principal{});
  entries_.at(id).shared = true;
}

namespace {
uint64_t decoded_bytes(const scene::Scene& s) {
  uint64_t b = s.vertices.size() * sizeof(scene::Vertex) + s.indices.size() * 4;
  for (auto& img : s.images) b += img.rgba8.size();
  return b;
}
}  // namespace

std::pair<size_t, uint64_t> SceneStore::held_by(const std::string& tenant) const {
  std::pair<size_t, uint64_t> held{0, 0};
  for (auto& [id, e] : entries_)
    if (!e.shared && e.owners.count(tenant)) ++held.first, held.second += e.bytes;
  return held;
}

const std::string* SceneStore::oldest_of(const std::string& tenant) const {
  for (auto it = lru_.rbegin(); it != lru_.rend(); ++it) {
    const Entry& e = entries_.at(*it);
    if (!e.shared && e.pins == 0 && e.owners.count(tenant)) return &*it;
  }
  return nullptr;
}

SceneStore::Added SceneStore::add(scene::Scene scene, const std::string& id, const Principal& owner) {
  auto it = entries_.find(id);
  const uint64_t bytes = it != entries_.end() ? it->second.bytes : decoded_bytes(scene);
  // The tenant's quota: its own least recently used scenes make room (an admin has none).
  if (!owner.sees_all() && (it == entries_.end() || !it->second.owners.count(owner.tenant))) {
    if (bytes > options_.tenant_max_bytes)
      throw protocol::Problem(507, "tenant-quota", "Tenant quota",
                              "the scene decodes to " + std::to_string(bytes >> 20) + " MiB; a tenant may keep " +
                                  std::to_string(options_.tenant_max_bytes >> 20) + " MiB of scenes (--tenant-max-scene-mb)");
    for (auto held = held_by(owner.tenant);
         held.first + 1 > options_.tenant_max_scenes || held.second + bytes > options_.tenant_max_bytes; held = held_by(owner.tenant)) {
      const std::string* victim = oldest_of(owner.tenant);
      if (!victim)
        throw protocol::Problem(507, "tenant-quota", "Tenant quota",
                                "this tenant keeps " + std::to_string(held.first) + " scenes (" + std::to_string(held.second >> 20) +
                                    " MiB), its quota (--tenant-max-scenes " + std::to_string(options_.tenant_max_scenes) +
                                    ", --tenant-max-scene-mb " + std::to_string(options_.tenant_max_bytes >> 20) +
                                    "), and streams hold all of them; close one or DELETE a scene first");
      std::string v = *victim;  // remove() may erase the list node it names
      remove(v, owner);
    }
    it = entries_.find(id);  // a scene it co-owned may have gone with its ownership
  }
  if (it != entries_.end()) {
    touch(it->second, id);
    bool created = it->second.owners.insert(owner.tenant).second;
    return {id, created};
  }
  // Over the count limit: the least recently used unpinned scene of the tenant holding the most
  // (the uploader's own when it holds as many), so that no tenant can lock the others out.
  while (entries_.size() >= options_.max_scenes) {
    std::map<std::string, size_t> count;
    for (auto& [eid, e] : entries_)
      if (!e.shared)
        for (auto& t : e.owners) ++count[t];
    const std::string* victim = fair_victim(count, owner.tenant, [&](const std::string& t) { return oldest_of(t); });
    if (!victim)
      throw protocol::Problem(507, "store-full", "Scene store full",
                              "the store holds " + std::to_string(entries_.size()) +
                                  " scenes (--max-scenes) and streams hold every one that could make room; retry later");
    std::string v = *victim;
    erase(v);
  }
  Entry e;
  e.owners.insert(owner.tenant);
  e.bytes = bytes;
  e.scene = std::make_shared<const scene::Scene>(std::move(scene));
  lru_.push_front(id);
  e.lru = lru_.begin();
  entries_.emplace(id, std::move(e));
  return {id, true};
}

const SceneStore::Entry& SceneStore::visible(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  if (it == entries_.end()) throw no_such_scene(id);
  const Entry& e = it->second;
  if (!e.shared && !who.sees_all() && !e.owners.count(who.tenant)) throw no_such_scene(id);
  return e;
}

bool SceneStore::sees(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  return it != entries_.end() && (it->second.shared || who.sees_all() || it->second.owners.count(who.tenant));
}

void SceneStore::add_owner(const std::string& id, const std::string& tenant) {
  if (auto it = entries_.find(id); it != entries_.end()) it->second.owners.insert(tenant);
}

const scene::Scene& SceneStore::scene(const std::string& id, const Principal& who) const { return *visible(id, who).scene; }
std::shared_ptr<const scene::Scene> SceneStore::shared_scene(const std::string& id, const Principal& who) const {
  return visible(id, who).scene;
}

void SceneStore::touch(Entry& e, const std::string& id) {
  lru_.erase(e.lru);
  lru_.push_front(id);
  e.lru = lru_.begin();
}

uint64_t SceneStore::resident_bytes() const {
  uint64_t total = 0;
  for (auto& [id, e] : entries_)
    if (e.gpu) total += e.gpu->gpu_bytes();
  return total;
}

size_t SceneStore::resident_count() const {
  size_t n = 0;
  for (auto& [id, e] : entries_) n += e.gpu ? 1 : 0;
  return n;
}

void SceneStore::evict_for(uint64_t incoming, const std::string& keep) {
  for (auto it = lru_.rbegin(); it != lru_.rend() && resident_bytes() + incoming > options_.gpu_budget_bytes; ++it) {
    Entry& e = entries_.at(*it);
    if (*it == keep || e.pins > 0 || !e.gpu) continue;
    e.gpu.reset();
  }
}

const GpuScene& SceneStore::resident(const std::string& id, Renderer& renderer, const Principal& who) {
  Entry& e = const_cast<Entry&>(visible(id, who));
  touch(e, id);
  if (!e.gpu) {
    // Estimate before uploading so the others make room first; the exact size is known after.
    const scene::Scene& s = *e.scene;
    uint64_t estimate = s.vertices.size() * sizeof(scene::Vertex) + s.indices.size() * 4;
    for (auto& img : s.images) estimate += img.rgba8.size() * 4 / 3;
    evict_for(estimate, id);
    e.gpu = renderer.upload(e.scene);
    ++e.uploads;
    evict_for(0, id);
  }
  return *e.gpu;
}

void SceneStore::remove(const std::string& id, const Principal& who) {
  Entry& e = const_cast<Entry&>(visible(id, who));
  if (who.sees_all()) e.owners.clear();
  else e.owners.erase(who.tenant);
  if (e.owners.empty()) erase(id);
}

void SceneStore::erase(const std::string& id) {
  auto it = entries_.find(id);
  if (it == entries_.end()) return;
  lru_.erase(it->second.lru);
  entries_.erase(it);
}

int SceneStore::pins(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  if (it == entries_.end()) return 0;
  if (who.sees_all()) return it->second.pins;
  auto p = it->second.pins_by.find(who.tenant);
  return p == it->second.pins_by.end() ? 0 : p->second;
}

int SceneStore::pins_lost_by_removal(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  if (it == entries_.end()) return 0;
  const Entry& e = it->second;
  bool last = who.sees_all() || (e.owners.size() == 1 && e.owners.count(who.tenant));
  return last ? e.pins : pins(id, who);
}

void SceneStore::pin(const std::string& id, const Principal& who) {
  Entry& e = const_cast<Entry&>(visible(id, who));
  ++e.pins;
  ++e.pins_by[who.tenant];
}

void SceneStore::unpin(const std::string& id, const Principal& who) {
  auto it = entries_.find(id);
  if (it == entries_.end()) return;
  Entry& e = it->second;
  auto p = e.pins_by.find(who.tenant);
  if (p == e.pins_by.end()) return;
  --e.pins;
  if (--p->second == 0) e.pins_by.erase(p);
}

nlohmann::json SceneStore::info(const std::string& id, const Principal& who) const {
  const Entry& e = visible(id, who);
  const scene::Scene& s = *e.scene;
  using nlohmann::json;
  std::vector<bool> drawn(s.node_names.size(), false);
  for (auto& d : s.draws)
    if (d.node < drawn.size()) drawn[d.node] = true;
  json nodes = json::array();
  for (size_t i = 0; i < s.node_names.size(); ++i)
    nodes.push_back({{"index", i}, {"name", s.node_names[i]}, {"mesh", bool(drawn[i])}});
  json materials = json::array();
  for (size_t i = 0; i < s.materials.size(); ++i) {
    const auto& m = s.materials[i];
    const char* alpha = m.alpha_mode == scene::AlphaMode::blend ? "BLEND" : m.alpha_mode == scene::AlphaMode::mask ? "MASK" : "OPAQUE";
    materials.push_back({{"index", i}, {"name", m.name}, {"alphaMode", alpha},
                         {"baseColorFactor", {m.base_color.r, m.base_color.g, m.base_color.b, m.base_color.a}},
                         {"metallicFactor", m.metallic}, {"roughnessFactor", m.roughness},
                         {"emissiveFactor", {m.emissive.r, m.emissive.g, m.emissive.b}}});
  }
  json cameras = json::array();
  for (size_t i = 0; i < s.cameras.size(); ++i)
    cameras.push_back({{"index", i}, {"name", s.cameras[i].name},
                       {"type", s.cameras[i].orthographic ? "orthographic" : "perspective"}});
  glm::vec3 c = s.bounds.center();
  return {{"id", id},
          {"nodes", nodes},
          {"materials", materials},
          {"cameras", cameras},
          {"variants", s.variants},
          {"bounds", {{"min", {s.bounds.min.x, s.bounds.min.y, s.bounds.min.z}},
                      {"max", {s.bounds.max.x, s.bounds.max.y, s.bounds.max.z}},
                      {"center", {c.x, c.y, c.z}},
                      {"radius", s.bounds.radius()}}},
          {"triangles", s.triangle_count()},
          {"warnings", s.warnings},
          {"gpu", {{"resident", bool(e.gpu)}, {"bytes", e.gpu ? e.gpu->gpu_bytes() : 0}, {"uploads", e.uploads},
                   {"pinned_by_sessions", pins(id, who)}}}};
}

nlohmann::json SceneStore::list(const Principal& who) const {
  nlohmann::json out = nlohmann::json::array();
  for (auto& id : lru_) {
    const Entry& e = entries_.at(id);
    if (!e.shared && !who.sees_all() && !e.owners.count(who.tenant)) continue;
    nlohmann::json item = {{"id", id}, {"triangles", e.scene->triangle_count()}, {"variants", e.scene->variants},
                           {"resident", bool(e.gpu)}, {"loaded", true}, {"bytes", e.bytes}};
    if (who.sees_all()) {  // an admin sees whose it is
      item["tenants"] = nlohmann::json::array();
      for (auto& t : e.owners) item["tenants"].push_back(e.shared ? "(shared)" : tenant_label(t));
    }
    out.push_back(item);
  }
  return {{"scenes", out}, {"resident_bytes", resident_bytes()}, {"budget_bytes", options_.gpu_budget_bytes}};
}

}  // namespace showroom::server
