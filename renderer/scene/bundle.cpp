#include "scene/bundle.h"

#include <zip.h>

#include <cctype>
#include <memory>
#include <sstream>

#include "core/errors.h"

namespace showroom::scene {


namespace {
std::string percent_decode_path(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit((unsigned char)s[i + 1]) && std::isxdigit((unsigned char)s[i + 2])) {
      out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::string normalize(const std::string& raw, const std::string& what) {
  std::string s = percent_decode_path(raw);
  if (s.empty()) throw invalid_scene(what + " is empty");
  for (char& c : s)
    if (c == '\\') c = '/';
  if (s[0] == '/') throw invalid_scene(what + " " + quote(raw) + " is an absolute path; only files inside the bundle can be named");
  auto colon = s.find(':');
  auto slash = s.find('/');
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash))
    throw invalid_scene(what + " " + quote(raw) + " has a scheme; only data: uris and relative paths inside the bundle are served");
  std::vector<std::string> parts;
  std::stringstream ss(s);
  std::string part;
  while (std::getline(ss, part, '/')) {
    if (part.empty() || part == ".") continue;
    if (part == "..") throw invalid_scene(what + " " + quote(raw) + " contains '..'; only files inside the bundle can be named");
    if (part.find('\0') != std::string::npos) throw invalid_scene(what + " " + quote(raw) + " contains a NUL byte");
    parts.push_back(part);
  }
  if (parts.empty()) throw invalid_scene(what + " " + quote(raw) + " names no file");
  std::string out;
  for (auto& p : parts) out += (out.empty() ? "" : "/") + p;
  return out;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i)
    if (std::tolower((unsigned char)s[s.size() - suffix.size() + i]) != suffix[i]) return false;
  return true;
}
}  // namespace

std::string Bundle::resolve_uri(const std::string& uri) { return normalize(uri, "uri"); }

void Bundle::add(const std::string& name, std::vector<uint8_t> data) {
  files[normalize(name, "bundle file name")] = std::move(data);
}

std::string Bundle::main_file() const {
  std::vector<std::string> found;
  for (auto& [name, _] : files)
    if (ends_with(name, ".gltf") || ends_with(name, ".glb")) found.push_back(name);
  if (found.empty()) throw invalid_input("the bundle holds no .gltf or .glb file");
  if (found.size() > 1) {
    std::string list;
    for (auto& f : found) list += (list.empty() ? "" : ", ") + f;
    throw invalid_input("the bundle holds several scene files (" + list + "); send one");
  }
  return found[0];
}

Bundle read_zip(const std::vector<uint8_t>& bytes, uint64_t max_total_bytes, MemoryBudget& budget) {
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* src = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &error);
  if (!src) throw invalid_input("cannot read the zip archive");
  zip_t* archive = zip_open_from_source(src, ZIP_RDONLY, &error);
  if (!archive) {
    std::string msg = zip_error_strerror(&error);
    zip_source_free(src);
    zip_error_fini(&error);
    throw invalid_input("the body is not a readable zip archive: " + msg);
  }
  std::unique_ptr<zip_t, decltype(&zip_discard)> guard(archive, &zip_discard);
  Bundle bundle;
  uint64_t total = 0;
  zip_int64_t n = zip_get_num_entries(archive, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(archive, i, 0, &st) != 0 || !(st.valid & ZIP_STAT_NAME) || !(st.valid & ZIP_STAT_SIZE))
      throw invalid_input("zip entry " + std::to_string(i) + " cannot be read");
    std::string name = st.name;
    if (!name.empty() && name.back() == '/') continue;  // a directory
    total += st.size;
    if (total > max_total_bytes)  // a zip bomb stops here, before inflating
      throw too_large("the zip archive inflates to more than " + std::to_string(max_total_bytes) +
                                " bytes, the body limit (--max-body-bytes)");
    budget.charge(st.size, "zip entry " + quote(name) + " (" + std::to_string(st.size) + " bytes inflated)");
    std::vector<uint8_t> data(st.size);
    zip_file_t* f = zip_fopen_index(archive, i, 0);
    if (!f) throw invalid_input("zip entry " + quote(name) + " cannot be opened (encrypted or unsupported compression?)");
    zip_int64_t got = zip_fread(f, data.data(), data.size());
    zip_fclose(f);
    if (got < 0 || uint64_t(got) != st.size) throw invalid_input("zip entry " + quote(name) + " is truncated or corrupt");
    bundle.add(name, std::move(data));
  }
  return bundle;
}

}  // namespace showroom::scene
