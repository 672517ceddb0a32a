#pragma once
// A structure-aware mutator for glTF (JSON or GLB), for libFuzzer's LLVMFuzzerCustomMutator. Byte
// flips rarely make a valid JSON document whose numbers point past their buffers, so the class of
// bug where a checked-looking structure hands bad offsets to a loader (an image's bufferView at
// byteOffset 2^32) went unfound. This parses the JSON and changes one structural value: an offset,
// a length, a stride, a count or an index set to a boundary or past it, or a list of indices
// (children, a scene's roots, joints) given a duplicate, a cycle or a stranger. A GLB keeps its
// BIN chunk. A quarter of the time, and whenever the JSON does not parse, libFuzzer's own byte
// mutation runs instead, so malformed JSON is still explored.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace showroom::fuzz {

inline bool structural_number(const std::string& key) {
  static const char* keys[] = {"byteOffset", "byteLength", "byteStride", "count",  "buffer", "bufferView", "indices",
                               "material",   "mesh",       "source",     "sampler", "index",  "texCoord",   "componentType",
                               "camera",     "skin",       "inverseBindMatrices", "skeleton", "light", "scene", "mode",
                               "width",      "height"};
  for (const char* k : keys)
    if (key == k) return true;
  return key.rfind("POSITION", 0) == 0 || key.rfind("NORMAL", 0) == 0 || key.rfind("TEXCOORD", 0) == 0 ||
         key.rfind("TANGENT", 0) == 0 || key.rfind("COLOR", 0) == 0 || key.rfind("JOINTS", 0) == 0 || key.rfind("WEIGHTS", 0) == 0;
}
inline bool index_list(const std::string& key) { return key == "children" || key == "nodes" || key == "joints" || key == "variants"; }

// The values worth changing, as JSON pointers: structural numbers and lists of indices.
inline void collect(const nlohmann::json& v, const nlohmann::json::json_pointer& at, const std::string& key,
                    std::vector<nlohmann::json::json_pointer>& numbers, std::vector<nlohmann::json::json_pointer>& lists) {
  if (v.is_number() && structural_number(key)) numbers.push_back(at);
  if (v.is_array() && index_list(key)) lists.push_back(at);
  if (v.is_object())
    for (auto& [k, x] : v.items()) collect(x, at / k, k, numbers, lists);
  else if (v.is_array())
    for (size_t i = 0; i < v.size(); ++i) collect(v[i], at / i, key, numbers, lists);
}

inline int64_t boundary(std::minstd_rand& rng, int64_t now, int64_t total) {
  const int64_t picks[] = {0,
                           1,
                           -1,
                           now + 1,
                           now - 1,
                           now + int64_t(rng() % 4096),
                           now * 2,
                           total,
                           total + 1,
                           total - 1,
                           int64_t(2147483647),
                           int64_t(2147483648),
                           int64_t(4294967295),
                           int64_t(4294967296),
                           int64_t(4294967296) + now,
                           int64_t(1) << 53,
                           int64_t(rng() % 100000)};
  return picks[rng() % (sizeof picks / sizeof picks[0])];
}

// One structural mutation of `doc` (returns false when it has nothing to change).
inline bool mutate_structure(nlohmann::json& doc, std::minstd_rand& rng, int64_t total_bytes) {
  std::vector<nlohmann::json::json_pointer> numbers, lists;
  collect(doc, nlohmann::json::json_pointer(), "", numbers, lists);
  size_t nodes = doc.contains("nodes") && doc["nodes"].is_array() ? doc["nodes"].size() : 0;
  int what = int(rng() % 8);
  if (what == 7 && nodes > 0) {  // a deep chain whose every node lists its child twice
    size_t first = nodes, depth = 2 + rng() % 40;
    for (size_t k = 0; k < depth; ++k) doc["nodes"].push_back({{"children", {first + k + 1, first + k + 1}}});
    doc["nodes"].push_back(nlohmann::json::object());
    if (doc.contains("scenes") && doc["scenes"].is_array() && !doc["scenes"].empty() && doc["scenes"][0].is_object())
      doc["scenes"][0]["nodes"].push_back(first);
    return true;
  }
  if (what >= 5 && !lists.empty()) {
    nlohmann::json& l = doc[lists[rng() % lists.size()]];
    switch (rng() % 4) {
      case 0:  // a duplicate
        if (!l.empty()) l.push_back(l[rng() % l.size()]);
        break;
      case 1:  // a node's own index, or its parent's: a cycle
        l.push_back(nodes ? int64_t(rng() % nodes) : 0);
        break;
      case 2:  // past the end
        l.push_back(int64_t(nodes + rng() % 3));
        break;
      default:
        l.push_back(boundary(rng, 0, total_bytes));
    }
    return true;
  }
  if (numbers.empty()) return false;
  nlohmann::json& n = doc[numbers[rng() % numbers.size()]];
  // Within +-2^53, so that the boundaries computed from it cannot overflow.
  constexpr double kLimit = 9007199254740992.0;
  double d = n.is_number_unsigned() ? double(n.get<uint64_t>()) : n.is_number_integer() ? double(n.get<int64_t>()) : n.get<double>();
  int64_t now = std::isfinite(d) ? int64_t(std::clamp(d, -kLimit, kLimit)) : 0;
  n = boundary(rng, now, total_bytes);
  return true;
}

inline size_t custom_mutate(uint8_t* data, size_t size, size_t max_size, unsigned seed) {
  std::minstd_rand rng(seed);
  if (rng() % 4 == 0) return LLVMFuzzerMutate(data, size, max_size);
  std::string_view in(reinterpret_cast<const char*>(data), size);
  bool glb = in.size() >= 20 && in.substr(0, 4) == "glTF" && in.substr(16, 4) == "JSON";
  std::string_view json_text = in, bin;
  if (glb) {
    uint32_t length;
    std::memcpy(&length, data + 12, 4);
    if (length > in.size() - 20) return LLVMFuzzerMutate(data, size, max_size);
    json_text = in.substr(20, length);
    size_t at = 20 + ((size_t(length) + 3) & ~size_t(3));
    if (at + 8 <= in.size()) bin = in.substr(at);  // the BIN chunk, header and all
  }
  nlohmann::json doc = nlohmann::json::parse(json_text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) return LLVMFuzzerMutate(data, size, max_size);
  int64_t total = bin.size() > 8 ? int64_t(bin.size() - 8) : int64_t(size);
  try {
    if (!mutate_structure(doc, rng, total)) return LLVMFuzzerMutate(data, size, max_size);
  } catch (const nlohmann::json::exception&) {  // a list that a byte mutation made something else
    return LLVMFuzzerMutate(data, size, max_size);
  }
  std::string text = doc.dump();
  std::string out;
  if (glb) {
    while (text.size() % 4) text += ' ';
    auto u32 = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    out = "glTF";
    u32(2);
    u32(uint32_t(20 + text.size() + bin.size()));
    u32(uint32_t(text.size()));
    out += "JSON";
    out += text;
    out += bin;
  } else {
    out = std::move(text);
  }
  if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

}  // namespace showroom::fuzz
