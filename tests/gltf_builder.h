#pragma once
// Builds small glTF assets in tests, as .gltf JSON with a base64 data: buffer or as .glb.
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace showroom::test {

inline std::string base64(const std::vector<uint8_t>& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    uint32_t v = in[i] << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    uint32_t v = (in[i] << 16) | (in[i + 1] << 8);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

struct GltfBuilder {
  nlohmann::json j = {{"asset", {{"version", "2.0"}}}, {"bufferViews", nlohmann::json::array()},
                      {"accessors", nlohmann::json::array()}};
  std::vector<uint8_t> bin;

  // Appends raw bytes as a bufferView and an accessor over it; returns the accessor index.
  int accessor(const void* data, size_t bytes, int component_type, const std::string& type, size_t count) {
    while (bin.size() % 4) bin.push_back(0);
    size_t offset = bin.size();
    bin.insert(bin.end(), static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + bytes);
    j["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    j["accessors"].push_back({{"bufferView", j["bufferViews"].size() - 1},
                              {"componentType", component_type},
                              {"type", type},
                              {"count", count}});
    return int(j["accessors"].size() - 1);
  }
  int floats(const std::vector<float>& v, const std::string& type, int per) {
    int a = accessor(v.data(), v.size() * 4, 5126, type, v.size() / per);
    if (type == "VEC3") {  // POSITION needs min/max; harmless elsewhere
      std::vector<float> mn(3, 1e30f), mx(3, -1e30f);
      for (size_t i = 0; i < v.size(); ++i) mn[i % 3] = std::min(mn[i % 3], v[i]), mx[i % 3] = std::max(mx[i % 3], v[i]);
      j["accessors"][a]["min"] = mn;
      j["accessors"][a]["max"] = mx;
    }
    return a;
  }
  int indices(const std::vector<uint32_t>& v) { return accessor(v.data(), v.size() * 4, 5125, "SCALAR", v.size()); }

  // A node with one triangle primitive; returns the mesh index.
  int mesh(int position, int normal, int index, int material = -1, int mode = 4) {
    nlohmann::json prim = {{"attributes", {{"POSITION", position}}}, {"mode", mode}};
    if (normal >= 0) prim["attributes"]["NORMAL"] = normal;
    if (index >= 0) prim["indices"] = index;
    if (material >= 0) prim["material"] = material;
    j["meshes"].push_back({{"primitives", {prim}}});
    return int(j["meshes"].size() - 1);
  }
  int node(nlohmann::json n) {
    j["nodes"].push_back(std::move(n));
    return int(j["nodes"].size() - 1);
  }
  void scene(std::vector<int> roots) { j["scenes"] = {{{"nodes", roots}}}, j["scene"] = 0; }

  std::string gltf() const {
    nlohmann::json out = j;
    out["buffers"] = {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
    return out.dump();
  }
  // declared_bytes: the buffer's byteLength when not the BIN chunk's size (a test of a lie).
  std::vector<uint8_t> glb(uint64_t declared_bytes = 0) const {
    nlohmann::json out = j;
    out["buffers"] = {{{"byteLength", declared_bytes ? declared_bytes : bin.size()}}};
    return glb_of(out);
  }
  // A .glb of this JSON (buffers as it says) with the builder's bytes as the BIN chunk.
  std::vector<uint8_t> glb_of(const nlohmann::json& out) const {
    std::string js = out.dump();
    while (js.size() % 4) js += ' ';
    std::vector<uint8_t> b = bin;
    while (b.size() % 4) b.push_back(0);
    std::vector<uint8_t> g;
    auto u32 = [&](uint32_t v) { for (int i = 0; i < 4; ++i) g.push_back(uint8_t(v >> (8 * i))); };
    g.insert(g.end(), {'g', 'l', 'T', 'F'});
    u32(2);
    u32(uint32_t(12 + 8 + js.size() + 8 + b.size()));
    u32(uint32_t(js.size()));
    u32(0x4E4F534A);
    g.insert(g.end(), js.begin(), js.end());
    u32(uint32_t(b.size()));
    u32(0x004E4942);
    g.insert(g.end(), b.begin(), b.end());
    return g;
  }
};

// A unit quad in the XY plane at z = `z`, facing +Z, as one mesh on one node.
inline GltfBuilder quad_scene(float z = 0.0f, float half = 1.0f) {
  GltfBuilder b;
  int p = b.floats({-half, -half, z, half, -half, z, half, half, z, -half, half, z}, "VEC3", 3);
  int n = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 2, 3});
  b.mesh(p, n, i);
  b.scene({b.node({{"mesh", 0}})});
  return b;
}

inline std::vector<uint8_t> bytes(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }

}  // namespace showroom::test
