#pragma once
// The uploads of POST /v1/scenes kept in a folder (--scene-dir) that the daemons of one
// deployment share (a ReadWriteMany volume): a scene stored through one replica can be rendered
// by id through another, and one evicted from memory (--max-scenes) or lost with a restart comes
// back. Per scene: ID.scene, the upload's bytes as sent, and ID.json, {"content_type", "owners"}
// (tenants). Each is written under a temporary name and renamed, so a reader never sees half a
// file. Read and written on the render thread only.
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace showroom::server {

class SceneArchive {
 public:
  struct Record {
    std::string content_type;  // the bytes': fixed when they are written
    std::set<std::string> owners;
  };
  struct Upload : Record {
    std::string bytes;
  };
  // Creates the folder; throws std::runtime_error when it cannot be made or written.
  explicit SceneArchive(std::filesystem::path dir);
  // Ids are content hashes, 40 lower-case hex digits: nothing else ever names a file here.
  static bool valid_id(const std::string& id);
  // Writes the upload when the folder has no record of it (the same files sent again in another
  // container, say another multipart boundary, keep the bytes and type first stored) and adds
  // `tenant` to its owners; throws std::runtime_error when the folder cannot take it.
  void save(const std::string& id, const std::string& content_type, const std::string& bytes, const std::string& tenant);
  // The record of `id` alone (the small file: owners are checked before any bytes are read), or
  // nothing (no record, an invalid id, an unreadable record).
  std::optional<Record> record(const std::string& id) const;
  // The upload of `id`, its bytes too, or nothing.
  std::optional<Upload> load(const std::string& id) const;
  // The ids of the folder's records and their records (an unreadable one is left out).
  std::vector<std::pair<std::string, Record>> records() const;
  // Drops `tenant`'s ownership (all: every owner's); the files go with the last owner.
  void remove(const std::string& id, const std::string& tenant, bool all);
  const std::filesystem::path& dir() const { return dir_; }

 private:
  void write_atomically(const std::filesystem::path& file, const std::string& bytes) const;
  std::filesystem::path dir_;
};

}  // namespace showroom::server
