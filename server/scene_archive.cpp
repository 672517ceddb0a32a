#include "scene_archive.h"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <random>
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
  // A temporary name no other writer uses: replicas share the folder, and in containers their
  // pids are alike (every daemon is pid 1).
  static std::atomic<uint64_t> counter{0};
  static const uint64_t nonce = std::random_device{}() * 0x9e3779b97f4a7c15ull ^ uint64_t(getpid());
  char host[64] = "";
  gethostname(host, sizeof host - 1);
  fs::path tmp = file;
  tmp += ".tmp-" + std::string(host) + "-" + std::to_string(nonce) + "-" + std::to_string(++counter);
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
  std::optional<Record> known = record(id);
  if (!known) {  // the bytes first, then the record that makes them readable
    write_atomically(dir_ / (id + ".scene"), bytes);
    known = Record{content_type, {}};
  }
  if (known->owners.count(tenant)) return;
  known->owners.insert(tenant);
  write_atomically(dir_ / (id + ".json"), nlohmann::json{{"content_type", known->content_type}, {"owners", known->owners}}.dump());
}

std::optional<SceneArchive::Record> SceneArchive::record(const std::string& id) const {
  if (!valid_id(id)) return std::nullopt;
  auto text = read_all(dir_ / (id + ".json"));
  if (!text) return std::nullopt;
  auto j = nlohmann::json::parse(*text, nullptr, false);
  if (!j.is_object() || !j.contains("content_type") || !j["content_type"].is_string() || !j.contains("owners") ||
      !j["owners"].is_array())
    return std::nullopt;
  Record r;
  r.content_type = j["content_type"];
  for (auto& o : j["owners"])
    if (o.is_string()) r.owners.insert(o.get<std::string>());
  return r;
}

std::optional<SceneArchive::Upload> SceneArchive::load(const std::string& id) const {
  std::optional<Record> r = record(id);
  if (!r) return std::nullopt;
  auto bytes = read_all(dir_ / (id + ".scene"));
  if (!bytes) return std::nullopt;
  Upload u;
  static_cast<Record&>(u) = std::move(*r);
  u.bytes = std::move(*bytes);
  return u;
}

std::vector<std::pair<std::string, SceneArchive::Record>> SceneArchive::records() const {
  std::vector<std::pair<std::string, Record>> out;
  std::error_code ec;
  for (auto it = fs::directory_iterator(dir_, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const fs::path& p = it->path();
    if (p.extension() != ".json") continue;
    std::string id = p.stem().string();
    if (std::optional<Record> r = record(id)) out.emplace_back(id, std::move(*r));  // record() checks the id
  }
  return out;
}

void SceneArchive::remove(const std::string& id, const std::string& tenant, bool all) {
  std::optional<Record> known = record(id);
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
