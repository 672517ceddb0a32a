#include "scene_archive.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace showroom::server {

namespace fs = std::filesystem;

SceneArchive::SceneArchive(fs::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_)) throw std::runtime_error("--scene-dir " + dir_.string() + " is not a folder that can be made");
  write_atomically(dir_ / ".probe", "");  // fails now, not at the first upload
  fs::remove(dir_ / ".probe", ec);
}

bool SceneArchive::valid_id(const std::string& id) {
  return id.size() == 40 && id.find_first_not_of("0123456789abcdef") == std::string::npos;
}

void SceneArchive::write_atomically(const fs::path& file, const std::string& bytes) const {
  // The temporary name is this process's, so two replicas writing the same file do not collide.
  fs::path tmp = file;
  tmp += ".tmp-" + std::to_string(getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error("cannot write " + tmp.string());
    }
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot rename into " + file.string());
  }
}

namespace {
std::optional<std::string> read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

void SceneArchive::save(const std::string& id, const std::string& content_type, const std::string& bytes, const std::string& tenant) {
  if (!valid_id(id)) throw std::runtime_error("not a scene id");
  std::error_code ec;
  // The bytes are named by their hash: one already there is the same upload.
  if (!fs::exists(dir_ / (id + ".scene"), ec)) write_atomically(dir_ / (id + ".scene"), bytes);
  std::optional<Upload> known = load(id);
  std::set<std::string> owners = known ? known->owners : std::set<std::string>{};
  if (known && owners.count(tenant)) return;
  owners.insert(tenant);
  nlohmann::json record = {{"content_type", content_type}, {"owners", owners}};
  write_atomically(dir_ / (id + ".json"), record.dump());
}

std::optional<SceneArchive::Upload> SceneArchive::load(const std::string& id) const {
  if (!valid_id(id)) return std::nullopt;
  auto record = read_all(dir_ / (id + ".json"));
  if (!record) return std::nullopt;
  auto j = nlohmann::json::parse(*record, nullptr, false);
  if (!j.is_object() || !j.contains("content_type") || !j["content_type"].is_string() || !j.contains("owners") ||
      !j["owners"].is_array())
    return std::nullopt;
  Upload u;
  u.content_type = j["content_type"];
  for (auto& o : j["owners"])
    if (o.is_string()) u.owners.insert(o.get<std::string>());
  auto bytes = read_all(dir_ / (id + ".scene"));
  if (!bytes) return std::nullopt;
  u.bytes = std::move(*bytes);
  return u;
}

void SceneArchive::remove(const std::string& id, const std::string& tenant, bool all) {
  std::optional<Upload> known = load(id);
  if (!known) return;
  if (all) known->owners.clear();
  else known->owners.erase(tenant);
  std::error_code ec;
  if (known->owners.empty()) {
    fs::remove(dir_ / (id + ".json"), ec);  // the record first: without it the bytes are never read
    fs::remove(dir_ / (id + ".scene"), ec);
    return;
  }
  write_atomically(dir_ / (id + ".json"), nlohmann::json{{"content_type", known->content_type}, {"owners", known->owners}}.dump());
}

}  // namespace showroom::server
