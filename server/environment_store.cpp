#include "core/clock.h"
#include "environment_store.h"

#include <chrono>

#include "environment/environment.h"
#include "problem.h"
#include "scene_store.h"

namespace showroom::server {

namespace {

protocol::Problem no_such_environment(const std::string& id) {
  return protocol::Problem(404, "not-found", "No such environment",
                           "no environment " + protocol::quote(id) + "; GET /v1/environments lists them (studio and none are built in)");
}
}  // namespace

bool is_builtin_environment(const std::string& id) { return id == "studio" || id == "none"; }

EnvironmentStore::Added EnvironmentStore::add(Renderer& renderer, const std::string& content_type, const std::string& bytes,
                                              const Principal& owner) {
  std::string type = content_type.substr(0, content_type.find(';'));
  while (!type.empty() && type.back() == ' ') type.pop_back();
  for (char& c : type) c = char(std::tolower((unsigned char)c));
  if (!type.empty() && type != "image/vnd.radiance" && type != "image/x-exr" && type != "image/aces" && type != "application/octet-stream")
    throw protocol::Problem(415, "unsupported-media-type", "Unsupported media type",
                            "Content-Type " + protocol::quote(type) +
                                " is not an environment; send an equirectangular Radiance HDR (image/vnd.radiance) or OpenEXR "
                                "(image/x-exr)");
  std::string id = content_hash({{"environment", std::string_view(bytes)}});
  auto held_by = [&](const std::string& tenant) {
    size_t n = 0;
    for (auto& [eid, e] : entries_) n += e.owners.count(tenant);
    return n;
  };
  auto found = entries_.find(id);
  bool owns = found != entries_.end() && found->second.owners.count(owner.tenant);
  // A new file is decoded and checked before anything makes room for it: a refused upload evicts nothing.
  auto t = Clock::now();
  environment::EnvironmentImage image;
  if (found == entries_.end()) {
    try {
      image = environment::decode({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
    } catch (const RenderError& e) {
      throw protocol::to_problem(e);
    }
  }
  const double decode_ms = ms_since(t);
  // The tenant's quota: its own least recently used environment makes room (an admin has none).
  while (!owner.sees_all() && !owns && held_by(owner.tenant) >= options_.tenant_max_environments) {
    const std::string* victim = oldest_of(owner.tenant);
    if (!victim)
      throw protocol::Problem(507, "tenant-quota", "Tenant quota",
                              "this tenant keeps " + std::to_string(held_by(owner.tenant)) + " environments (--tenant-max-environments " +
                                  std::to_string(options_.tenant_max_environments) +
                                  ") and streams render with all of them; DELETE one or switch a stream first");
    drop(renderer, std::string(*victim), owner.tenant);
  }
  found = entries_.find(id);
  if (found != entries_.end()) {
    found->second.last_used = ++clock_;
    bool created = found->second.owners.insert(owner.tenant).second;
    return {id, created};
  }
  // Full: the least recently used environment of the tenant that holds the most (the uploader's
  // own when it holds as many) that no stream renders with.
  while (entries_.size() >= options_.max_environments) {
    std::map<std::string, size_t> count;
    for (auto& [eid, e] : entries_)
      for (auto& t : e.owners) ++count[t];
    const std::string* victim = fair_victim(count, owner.tenant, [&](const std::string& t) { return oldest_of(t); });
    if (!victim)
      throw protocol::Problem(507, "too-many-environments", "Too many environments",
                              "the daemon keeps at most " + std::to_string(options_.max_environments) +
                                  " environments (--max-environments) and streams render with every one; retry later");
    std::string v = *victim;
    renderer.remove_environment(v);  // for every owner
    entries_.erase(v);
  }
  Entry e;
  e.width = image.width;
  e.height = image.height;
  e.file_bytes = bytes.size();
  e.decode_ms = decode_ms;
  try {
    e.prefilter_ms = renderer.add_environment(id, std::move(image)).prefilter_ms();
  } catch (const RenderError& err) {
    throw protocol::to_problem(err);
  }
  e.owners.insert(owner.tenant);
  e.last_used = ++clock_;
  entries_[id] = std::move(e);
  return {id, true};
}

const std::string* EnvironmentStore::oldest_of(const std::string& tenant) const {
  const std::string* best = nullptr;
  uint64_t at = UINT64_MAX;
  for (auto& [id, e] : entries_)
    if (e.owners.count(tenant) && streams_using(id) == 0 && e.last_used < at) best = &id, at = e.last_used;
  return best;
}

// `tenant`'s ownership goes; the environment with its last owner.
void EnvironmentStore::drop(Renderer& renderer, const std::string& id, const std::string& tenant) {
  Entry& e = entries_.at(id);
  e.owners.erase(tenant);
  if (e.owners.empty()) {
    renderer.remove_environment(id);
    entries_.erase(id);
  }
}

const EnvironmentStore::Entry& EnvironmentStore::visible(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  if (it == entries_.end() || (!who.sees_all() && !it->second.owners.count(who.tenant))) throw no_such_environment(id);
  return it->second;
}

void EnvironmentStore::check_visible(const std::string& id, const Principal& who) const {
  if (!is_builtin_environment(id)) visible(id, who).last_used = ++clock_;
}

int EnvironmentStore::streams_using(const std::string& id) const {
  int n = 0;
  for (auto& [session, env] : in_use_) n += env == id;
  return n;
}

nlohmann::json EnvironmentStore::info(const std::string& id, const Principal& who) const {
  const Entry& e = visible(id, who);
  return {{"id", id},           {"width", e.width},         {"height", e.height},          {"bytes", e.file_bytes},
          {"decode_ms", e.decode_ms}, {"prefilter_ms", e.prefilter_ms}, {"streams", streams_using(id)}, {"builtin", false}};
}

nlohmann::json EnvironmentStore::list(const Principal& who, Renderer& renderer) const {
  const auto& studio = renderer.studio_environment();
  nlohmann::json out = nlohmann::json::array();
  out.push_back({{"id", "studio"}, {"width", studio.width()}, {"height", studio.height()}, {"prefilter_ms", studio.prefilter_ms()},
                 {"builtin", true}, {"description", "soft boxes over a dim gradient, generated procedurally"}});
  out.push_back({{"id", "none"}, {"builtin", true}, {"description", "no environment light; the studio gradient behind"}});
  for (auto& [id, e] : entries_) {
    if (!who.sees_all() && !e.owners.count(who.tenant)) continue;
    nlohmann::json item = info(id, who);
    if (who.sees_all()) {  // an admin sees whose it is
      item["tenants"] = nlohmann::json::array();
      for (auto& t : e.owners) item["tenants"].push_back(tenant_label(t));
    }
    out.push_back(item);
  }
  return out;
}

void EnvironmentStore::remove(Renderer& renderer, const std::string& id, const Principal& who) {
  if (is_builtin_environment(id))
    throw protocol::Problem(405, "method-not-allowed", "Built in", "environment " + protocol::quote(id) + " is built in");
  visible(id, who);
  if (int n = streams_using(id); n > 0)
    throw protocol::Problem(409, "environment-in-use", "Environment in use",
                            "environment " + protocol::quote(id) + " lights " + std::to_string(n) +
                                " stream session(s); switch them to another env or close them first");
  if (who.sees_all()) entries_.at(id).owners = {who.tenant};  // an admin's DELETE takes it from every owner
  drop(renderer, id, who.tenant);
}

}  // namespace showroom::server
