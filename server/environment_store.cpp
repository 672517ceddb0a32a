#include "environment_store.h"

#include <chrono>

#include "environment/environment.h"
#include "problem.h"
#include "scene_store.h"

namespace showroom::server {

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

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
  auto found = entries_.find(id);
  if (found != entries_.end()) {
    bool created = found->second.owners.insert(owner.tenant).second;
    return {id, created};
  }
  if (entries_.size() >= kMaxEnvironments)
    throw protocol::Problem(507, "too-many-environments", "Too many environments",
                            "the daemon keeps at most " + std::to_string(kMaxEnvironments) + " environments; DELETE one first");
  auto t = Clock::now();
  environment::EnvironmentImage image;
  try {
    image = environment::decode({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
  } catch (const RenderError& e) {
    throw protocol::to_problem(e);
  }
  Entry e;
  e.width = image.width;
  e.height = image.height;
  e.file_bytes = bytes.size();
  e.decode_ms = ms_since(t);
  try {
    e.prefilter_ms = renderer.add_environment(id, std::move(image)).prefilter_ms();
  } catch (const RenderError& err) {
    throw protocol::to_problem(err);
  }
  e.owners.insert(owner.tenant);
  entries_[id] = std::move(e);
  return {id, true};
}

const EnvironmentStore::Entry& EnvironmentStore::visible(const std::string& id, const Principal& who) const {
  auto it = entries_.find(id);
  if (it == entries_.end() || (!who.sees_all() && !it->second.owners.count(who.tenant))) throw no_such_environment(id);
  return it->second;
}

void EnvironmentStore::check_visible(const std::string& id, const Principal& who) const {
  if (!is_builtin_environment(id)) visible(id, who);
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
  for (auto& [id, e] : entries_)
    if (who.sees_all() || e.owners.count(who.tenant)) out.push_back(info(id, who));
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
  Entry& e = entries_.at(id);
  if (who.sees_all()) e.owners.clear();
  else e.owners.erase(who.tenant);
  if (e.owners.empty()) {
    renderer.remove_environment(id);
    entries_.erase(id);
  }
}

}  // namespace showroom::server
