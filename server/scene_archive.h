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

namespace showroom::server {

class SceneArchive {
 public:
  struct Upload {
    std::string content_type, bytes;
    std::set<std::string> owners;
  };
  // Creates the folder; throws std::runtime_error when it cannot be made or written.
  explicit SceneArchive(std::filesystem::path dir);
  // Ids are content hashes, 40 lower-case hex digits: nothing else ever names a file here.
  static bool valid_id(const std::string& id);
  // Writes the upload (if it is not there yet) and adds `tenant` to its owners; throws
  // std::runtime_error when the folder cannot take it.
  void save(const std::string& id, const std::string& content_type, const std::string& bytes, const std::string& tenant);
  // The upload of `id`, or nothing (no such file, an invalid id, an unreadable record).
  std::optional<Upload> load(const std::string& id) const;
  // Drops `tenant`'s ownership (all: every owner's); the files go with the last owner.
  void remove(const std::string& id, const std::string& tenant, bool all);
  const std::filesystem::path& dir() const { return dir_; }

 private:
  void write_atomically(const std::filesystem::path& file, const std::string& bytes) const;
  std::filesystem::path dir_;
};

}  // namespace showroom::server
