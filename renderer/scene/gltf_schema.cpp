#include "scene/gltf_schema.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "core/errors.h"

namespace showroom::scene {


JsonShape scan_json(std::string_view text) {
  JsonShape shape;
  int depth = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    switch (c) {
      case '"': in_string = true, ++shape.values; break;
      case '[':
      case '{':
        ++shape.values;
        if (++depth > kMaxJsonDepth)
          throw invalid_scene("the glTF JSON nests arrays and objects more than " + std::to_string(kMaxJsonDepth) +
                              " deep (at byte " + std::to_string(i) + ")");
        shape.depth = std::max(shape.depth, depth);
        break;
      case ']':
      case '}': --depth; break;
      case ',': ++shape.values; break;
      default: break;
    }
  }
  return shape;
}

std::optional<uint64_t> glb_bin_chunk_size(std::string_view glb) {
  std::string_view json = glb_json_chunk(glb);
  if (json.empty()) return std::nullopt;
  // Chunk 0 is padded to 4 bytes; chunk 1: length, type "BIN\0", data.
  uint64_t at = 20 + ((uint64_t(json.size()) + 3) & ~uint64_t(3));
  if (at > glb.size() || glb.size() - at < 8 || glb.substr(size_t(at) + 4, 4) != std::string_view("BIN\0", 4)) return std::nullopt;
  uint32_t length;
  std::memcpy(&length, glb.data() + at, 4);
  return std::min<uint64_t>(length, glb.size() - at - 8);
}

std::string_view glb_json_chunk(std::string_view glb) {
  // Header: magic, version, length; then chunk 0: length, type "JSON", data.
  if (glb.size() < 20 || glb.substr(0, 4) != "glTF" || glb.substr(16, 4) != "JSON") return {};
  uint32_t length;
  std::memcpy(&length, glb.data() + 12, 4);
  if (length > glb.size() - 20) return {};
  return glb.substr(20, length);
}

namespace {

enum class T { object, objects, index, uint, number, numbers, string, strings, boolean, indices, attributes };
struct Prop {
  const char* name;
  T type;
  const char* kind = nullptr;  // object, objects: the kind of the object(s)
  int count = 0;               // numbers: how many (0: any)
};
using Kind = std::vector<Prop>;

// The properties of glTF 2.0 (and of the extensions showroomd reads) that tinygltf or the importer
// use, by kind of object. Properties not listed are not checked; `extensions` and `extras` are
// checked for every object below.
const std::map<std::string, Kind>& kinds() {
  static const std::map<std::string, Kind> k = {
      {"glTF",
       {{"asset", T::object, "asset"}, {"scene", T::index}, {"scenes", T::objects, "scene"}, {"nodes", T::objects, "node"},
        {"meshes", T::objects, "mesh"}, {"accessors", T::objects, "accessor"}, {"bufferViews", T::objects, "bufferView"},
        {"buffers", T::objects, "buffer"}, {"materials", T::objects, "material"}, {"textures", T::objects, "texture"},
        {"images", T::objects, "image"}, {"samplers", T::objects, "sampler"}, {"cameras", T::objects, "camera"},
        {"skins", T::objects, "skin"}, {"animations", T::objects, "animation"}, {"extensionsUsed", T::strings},
        {"extensionsRequired", T::strings}}},
      {"asset", {{"version", T::string}, {"minVersion", T::string}, {"generator", T::string}, {"copyright", T::string}}},
      {"scene", {{"nodes", T::indices}, {"name", T::string}}},
      {"node",
       {{"camera", T::index}, {"children", T::indices}, {"skin", T::index}, {"matrix", T::numbers, nullptr, 16},
        {"mesh", T::index}, {"rotation", T::numbers, nullptr, 4}, {"scale", T::numbers, nullptr, 3},
        {"translation", T::numbers, nullptr, 3}, {"weights", T::numbers}, {"name", T::string}}},
      {"mesh", {{"primitives", T::objects, "primitive"}, {"weights", T::numbers}, {"name", T::string}}},
      {"primitive",
       {{"attributes", T::attributes}, {"indices", T::index}, {"material", T::index}, {"mode", T::uint},
        {"targets", T::objects, "target"}}},
      {"target", {}},
      {"accessor",
       {{"bufferView", T::index}, {"byteOffset", T::uint}, {"componentType", T::uint}, {"normalized", T::boolean},
        {"count", T::uint}, {"type", T::string}, {"max", T::numbers}, {"min", T::numbers}, {"sparse", T::object, "sparse"},
        {"name", T::string}}},
      {"sparse", {{"count", T::uint}, {"indices", T::object, "sparseIndices"}, {"values", T::object, "sparseValues"}}},
      {"sparseIndices", {{"bufferView", T::index}, {"byteOffset", T::uint}, {"componentType", T::uint}}},
      {"sparseValues", {{"bufferView", T::index}, {"byteOffset", T::uint}}},
      {"bufferView",
       {{"buffer", T::index}, {"byteOffset", T::uint}, {"byteLength", T::uint}, {"byteStride", T::uint},
        {"target", T::uint}, {"name", T::string}}},
      {"buffer", {{"uri", T::string}, {"byteLength", T::uint}, {"name", T::string}}},
      {"material",
       {{"name", T::string}, {"pbrMetallicRoughness", T::object, "pbrMetallicRoughness"},
        {"normalTexture", T::object, "normalTextureInfo"}, {"occlusionTexture", T::object, "occlusionTextureInfo"},
        {"emissiveTexture", T::object, "textureInfo"}, {"emissiveFactor", T::numbers, nullptr, 3},
        {"alphaMode", T::string}, {"alphaCutoff", T::number}, {"doubleSided", T::boolean}}},
      {"pbrMetallicRoughness",
       {{"baseColorFactor", T::numbers, nullptr, 4}, {"baseColorTexture", T::object, "textureInfo"},
        {"metallicFactor", T::number}, {"roughnessFactor", T::number},
        {"metallicRoughnessTexture", T::object, "textureInfo"}}},
      {"textureInfo", {{"index", T::index}, {"texCoord", T::uint}}},
      {"normalTextureInfo", {{"index", T::index}, {"texCoord", T::uint}, {"scale", T::number}}},
      {"occlusionTextureInfo", {{"index", T::index}, {"texCoord", T::uint}, {"strength", T::number}}},
      {"texture", {{"sampler", T::index}, {"source", T::index}, {"name", T::string}}},
      {"image", {{"uri", T::string}, {"mimeType", T::string}, {"bufferView", T::index}, {"name", T::string}}},
      {"sampler",
       {{"magFilter", T::uint}, {"minFilter", T::uint}, {"wrapS", T::uint}, {"wrapT", T::uint}, {"name", T::string}}},
      {"camera",
       {{"type", T::string}, {"perspective", T::object, "perspective"}, {"orthographic", T::object, "orthographic"},
        {"name", T::string}}},
      {"perspective", {{"aspectRatio", T::number}, {"yfov", T::number}, {"zfar", T::number}, {"znear", T::number}}},
      {"orthographic", {{"xmag", T::number}, {"ymag", T::number}, {"zfar", T::number}, {"znear", T::number}}},
      {"skin", {{"inverseBindMatrices", T::index}, {"skeleton", T::index}, {"joints", T::indices}, {"name", T::string}}},
      {"animation", {{"name", T::string}}},
      // Extensions.
      {"KHR_lights_punctual", {{"lights", T::objects, "light"}}},
      {"light",
       {{"type", T::string}, {"color", T::numbers, nullptr, 3}, {"intensity", T::number}, {"range", T::number},
        {"spot", T::object, "spot"}, {"name", T::string}}},
      {"spot", {{"innerConeAngle", T::number}, {"outerConeAngle", T::number}}},
      {"nodeLight", {{"light", T::index}}},
      {"KHR_materials_variants", {{"variants", T::objects, "variant"}}},
      {"variant", {{"name", T::string}}},
      {"primitiveVariants", {{"mappings", T::objects, "mapping"}}},
      {"mapping", {{"material", T::index}, {"variants", T::indices}, {"name", T::string}}},
      {"KHR_materials_emissive_strength", {{"emissiveStrength", T::number}}},
      {"KHR_materials_ior", {{"ior", T::number}}},
      {"KHR_materials_specular",
       {{"specularFactor", T::number}, {"specularTexture", T::object, "textureInfo"}, {"specularColorFactor", T::numbers, nullptr, 3},
        {"specularColorTexture", T::object, "textureInfo"}}},
      {"KHR_materials_clearcoat",
       {{"clearcoatFactor", T::number}, {"clearcoatTexture", T::object, "textureInfo"}, {"clearcoatRoughnessFactor", T::number},
        {"clearcoatRoughnessTexture", T::object, "textureInfo"}, {"clearcoatNormalTexture", T::object, "normalTextureInfo"}}},
      {"KHR_materials_sheen",
       {{"sheenColorFactor", T::numbers, nullptr, 3}, {"sheenColorTexture", T::object, "textureInfo"},
        {"sheenRoughnessFactor", T::number}, {"sheenRoughnessTexture", T::object, "textureInfo"}}},
      {"KHR_materials_transmission", {{"transmissionFactor", T::number}, {"transmissionTexture", T::object, "textureInfo"}}},
      {"KHR_materials_volume",
       {{"thicknessFactor", T::number}, {"thicknessTexture", T::object, "textureInfo"}, {"attenuationDistance", T::number},
        {"attenuationColor", T::numbers, nullptr, 3}}},
      {"KHR_materials_diffuse_transmission",
       {{"diffuseTransmissionFactor", T::number}, {"diffuseTransmissionTexture", T::object, "textureInfo"},
        {"diffuseTransmissionColorFactor", T::numbers, nullptr, 3}, {"diffuseTransmissionColorTexture", T::object, "textureInfo"}}},
      {"SHOWROOM_materials_subsurface",
       {{"profile", T::string}, {"variances", T::numbers}, {"weights", T::numbers}, {"mmPerUnit", T::number}}},
      {"SHOWROOM_materials_carpaint",
       {{"flakeDensity", T::number}, {"flakeSize", T::number}, {"flakeRoughness", T::number}, {"flakeColor", T::numbers, nullptr, 3},
        {"flipColor", T::numbers, nullptr, 3}, {"flipStrength", T::number}}},
      {"SHOWROOM_glow",
       {{"color", T::numbers, nullptr, 3}, {"intensity", T::number}, {"size", T::number}, {"radius", T::number}}},
      {"SHOWROOM_reflection_probe", {{"extents", T::numbers, nullptr, 3}, {"center", T::numbers, nullptr, 3}}},
      {"SHOWROOM_planar_reflector", {}},
      {"KHR_texture_transform",
       {{"offset", T::numbers, nullptr, 2}, {"rotation", T::number}, {"scale", T::numbers, nullptr, 2},
        {"texCoord", T::uint}}},
  };
  return k;
}

// Which kind an extension's object is, by the kind of object it extends.
const char* extension_kind(const std::string& owner, const std::string& ext) {
  static const std::map<std::pair<std::string, std::string>, const char*> k = {
      {{"glTF", "KHR_lights_punctual"}, "KHR_lights_punctual"},
      {{"glTF", "KHR_materials_variants"}, "KHR_materials_variants"},
      {{"node", "KHR_lights_punctual"}, "nodeLight"},
      {{"node", "SHOWROOM_glow"}, "SHOWROOM_glow"},
      {{"node", "SHOWROOM_reflection_probe"}, "SHOWROOM_reflection_probe"},
      {{"node", "SHOWROOM_planar_reflector"}, "SHOWROOM_planar_reflector"},
      {{"primitive", "KHR_materials_variants"}, "primitiveVariants"},
      {{"material", "KHR_materials_emissive_strength"}, "KHR_materials_emissive_strength"},
      {{"material", "KHR_materials_ior"}, "KHR_materials_ior"},
      {{"material", "KHR_materials_specular"}, "KHR_materials_specular"},
      {{"material", "KHR_materials_clearcoat"}, "KHR_materials_clearcoat"},
      {{"material", "SHOWROOM_materials_carpaint"}, "SHOWROOM_materials_carpaint"},
      {{"material", "KHR_materials_transmission"}, "KHR_materials_transmission"},
      {{"material", "KHR_materials_sheen"}, "KHR_materials_sheen"},
      {{"material", "KHR_materials_volume"}, "KHR_materials_volume"},
      {{"material", "KHR_materials_diffuse_transmission"}, "KHR_materials_diffuse_transmission"},
      {{"material", "SHOWROOM_materials_subsurface"}, "SHOWROOM_materials_subsurface"},
      {{"textureInfo", "KHR_texture_transform"}, "KHR_texture_transform"},
      {{"normalTextureInfo", "KHR_texture_transform"}, "KHR_texture_transform"},
      {{"occlusionTextureInfo", "KHR_texture_transform"}, "KHR_texture_transform"},
  };
  auto it = k.find({owner, ext});
  return it == k.end() ? nullptr : it->second;
}

std::string pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw invalid_scene((where.empty() ? std::string("/") : where) + ": " + what);
}

bool finite_number(const nlohmann::json& v) { return v.is_number() && std::isfinite(v.get<double>()); }
bool whole(const nlohmann::json& v, double max) {
  if (v.is_number_unsigned()) return v.get<uint64_t>() <= uint64_t(max);
  if (v.is_number_integer()) return false;  // negative
  if (!finite_number(v)) return false;
  double d = v.get<double>();
  return d >= 0 && d <= max && d == std::floor(d);
}

void check_object(const nlohmann::json& v, const std::string& kind, const std::string& where);

void check_value(const nlohmann::json& v, const Prop& p, const std::string& where) {
  constexpr double kMaxIndex = 2147483647.0;  // tinygltf keeps indices in an int
  constexpr double kMaxUint = 9007199254740992.0;  // 2^53: exact in a double
  switch (p.type) {
    case T::object: check_object(v, p.kind, where); break;
    case T::objects:
      if (!v.is_array()) fail(where, "expected an array");
      for (size_t i = 0; i < v.size(); ++i) check_object(v[i], p.kind, where + "/" + std::to_string(i));
      break;
    case T::index:
      if (!whole(v, kMaxIndex)) fail(where, "expected a non-negative integer index");
      break;
    case T::uint:
      if (!whole(v, kMaxUint)) fail(where, "expected a non-negative integer");
      break;
    case T::number:
      if (!finite_number(v)) fail(where, "expected a finite number");
      break;
    case T::numbers:
      if (!v.is_array() || (p.count && v.size() != size_t(p.count)))
        fail(where, p.count ? "expected an array of " + std::to_string(p.count) + " numbers" : "expected an array of numbers");
      for (size_t i = 0; i < v.size(); ++i)
        if (!finite_number(v[i])) fail(where + "/" + std::to_string(i), "expected a finite number");
      break;
    case T::string:
      if (!v.is_string()) fail(where, "expected a string");
      break;
    case T::strings:
      if (!v.is_array()) fail(where, "expected an array of strings");
      for (size_t i = 0; i < v.size(); ++i)
        if (!v[i].is_string()) fail(where + "/" + std::to_string(i), "expected a string");
      break;
    case T::boolean:
      if (!v.is_boolean()) fail(where, "expected true or false");
      break;
    case T::indices:
      if (!v.is_array()) fail(where, "expected an array of non-negative integer indices");
      for (size_t i = 0; i < v.size(); ++i)
        if (!whole(v[i], kMaxIndex)) fail(where + "/" + std::to_string(i), "expected a non-negative integer index");
      break;
    case T::attributes:
      if (!v.is_object()) fail(where, "expected an object of accessor indices");
      for (auto& [name, index] : v.items())
        if (name != "extensions" && name != "extras" && !whole(index, kMaxIndex)) fail(where + "/" + pointer_token(name), "expected a non-negative integer index");
      break;
  }
}

void check_object(const nlohmann::json& v, const std::string& kind, const std::string& where) {
  if (!v.is_object()) fail(where, "expected an object");
  const Kind& props = kinds().at(kind);
  for (const Prop& p : props) {
    auto it = v.find(p.name);
    if (it != v.end()) check_value(*it, p, where + "/" + p.name);
  }
  // targets: an object of accessor indices, like attributes.
  if (kind == "target") check_value(v, Prop{"", T::attributes}, where);
  auto ext = v.find("extensions");
  if (ext == v.end()) return;
  if (!ext->is_object()) fail(where + "/extensions", "expected an object");
  for (auto& [name, e] : ext->items()) {
    std::string w = where + "/extensions/" + pointer_token(name);
    if (!e.is_object()) fail(w, "expected an object");
    if (const char* k = extension_kind(kind, name)) check_object(e, k, w);
  }
}

}  // namespace

void check_gltf_structure(const nlohmann::json& doc, std::optional<uint64_t> glb_bin) {
  // After check_gltf_schema: every value read here that is present has its type, and indices and
  // sizes are whole numbers under 2^53, so sums of two cannot overflow 64 bits.
  static const nlohmann::json empty = nlohmann::json::array();
  auto list = [&](const char* key) -> const nlohmann::json& {
    auto it = doc.find(key);
    return it == doc.end() ? empty : *it;
  };
  auto size_of = [](const nlohmann::json& o, const char* key, uint64_t fallback) {
    auto it = o.find(key);
    return it == o.end() ? fallback : it->get<uint64_t>();
  };
  const nlohmann::json& buffers = list("buffers");
  const nlohmann::json& views = list("bufferViews");
  std::vector<uint64_t> buffer_bytes;
  for (size_t b = 0; b < buffers.size(); ++b) {
    std::string where = "/buffers/" + std::to_string(b);
    if (!buffers[b].contains("byteLength")) fail(where, "byteLength is required");
    uint64_t n = size_of(buffers[b], "byteLength", 0);
    if (n == 0) fail(where + "/byteLength", "must be at least 1");
    // In a GLB every buffer without a uri is read from the BIN chunk (tinygltf checks only the
    // chunk's declared length, which may pass the end of the file).
    if (glb_bin && !buffers[b].contains("uri") && n > *glb_bin)
      fail(where + "/byteLength", std::to_string(n) + " bytes, but the GLB's BIN chunk holds " + std::to_string(*glb_bin));
    buffer_bytes.push_back(n);
  }
  for (size_t v = 0; v < views.size(); ++v) {
    const nlohmann::json& view = views[v];
    std::string where = "/bufferViews/" + std::to_string(v);
    if (!view.contains("buffer")) fail(where, "buffer is required");
    if (!view.contains("byteLength")) fail(where, "byteLength is required");
    uint64_t b = size_of(view, "buffer", 0), offset = size_of(view, "byteOffset", 0), length = size_of(view, "byteLength", 0);
    if (b >= buffer_bytes.size())
      fail(where + "/buffer", "names buffers[" + std::to_string(b) + "], but the asset has " + std::to_string(buffer_bytes.size()));
    if (length == 0) fail(where + "/byteLength", "must be at least 1");
    if (offset > buffer_bytes[b] || length > buffer_bytes[b] - offset)
      fail(where, "spans bytes " + std::to_string(offset) + ".." + std::to_string(offset + length) + " of buffers[" +
                      std::to_string(b) + "], which holds " + std::to_string(buffer_bytes[b]) + " bytes");
    if (view.contains("byteStride")) {
      uint64_t stride = size_of(view, "byteStride", 0);
      if (stride < 4 || stride > 252 || stride % 4) fail(where + "/byteStride", "must be a multiple of 4 from 4 to 252");
    }
  }
  const nlohmann::json& images = list("images");
  for (size_t i = 0; i < images.size(); ++i) {
    auto it = images[i].find("bufferView");
    if (it == images[i].end()) continue;
    std::string where = "/images/" + std::to_string(i);
    if (images[i].contains("uri")) fail(where, "has both a uri and a bufferView");
    if (it->get<uint64_t>() >= views.size())
      fail(where + "/bufferView", "names bufferViews[" + std::to_string(it->get<uint64_t>()) + "], but the asset has " +
                                      std::to_string(views.size()));
  }
  // The forest: one parent each, each child once, no cycle.
  const nlohmann::json& nodes = list("nodes");
  const size_t n = nodes.size();
  std::vector<int64_t> parent(n, -1);
  std::pair<std::string, std::string> second;  // the first second parent (or child listed twice): where, what
  for (size_t i = 0; i < n; ++i) {
    auto it = nodes[i].find("children");
    if (it == nodes[i].end()) continue;
    for (size_t k = 0; k < it->size(); ++k) {
      uint64_t c = (*it)[k].get<uint64_t>();
      std::string where = "/nodes/" + std::to_string(i) + "/children/" + std::to_string(k);
      if (c >= n) fail(where, "names nodes[" + std::to_string(c) + "], but the asset has " + std::to_string(n) + " nodes");
      if (c == i) fail(where, "nodes[" + std::to_string(c) + "] cannot be its own child");
      // Reported after cycles, which explain a second parent when there is one.
      if (parent[c] >= 0 && second.first.empty())
        second = {where, parent[c] == int64_t(i) ? "lists nodes[" + std::to_string(c) + "] a second time; a node appears once in the forest"
                                                 : "nodes[" + std::to_string(c) + "] would have two parents, nodes[" +
                                                       std::to_string(parent[c]) + "] and nodes[" + std::to_string(i) +
                                                       "]; glTF nodes form a forest"};
      parent[c] = int64_t(i);
    }
  }
  // One parent each: a chain longer than the node count is a cycle. Each node's chain is walked
  // once: a node already known to reach a root ends the walk.
  std::vector<uint8_t> state(n, 0);  // 0 not seen, 1 on the chain being walked, 2 reaches a root
  std::vector<size_t> chain;
  for (size_t i = 0; i < n; ++i) {
    chain.clear();
    for (size_t at = i;;) {
      if (state[at] == 2) break;
      if (state[at] == 1) fail("/nodes/" + std::to_string(at), "is part of a node cycle (each of its ancestors has a parent)");
      state[at] = 1;
      chain.push_back(at);
      if (parent[at] < 0) break;
      at = size_t(parent[at]);
    }
    for (size_t c : chain) state[c] = 2;
  }
  if (!second.first.empty()) fail(second.first, second.second);
}

const std::vector<std::string>& supported_extensions() {
  static const std::vector<std::string> s = {"KHR_lights_punctual",     "KHR_materials_emissive_strength",
                                             "KHR_materials_variants",  "KHR_texture_transform",
                                             "KHR_materials_ior",       "KHR_materials_specular",
                                             "KHR_materials_clearcoat", "SHOWROOM_materials_carpaint",
                                             "KHR_materials_transmission", "KHR_materials_volume",
                                             "KHR_materials_sheen",     "SHOWROOM_glow",
                                             "SHOWROOM_reflection_probe", "SHOWROOM_planar_reflector",
                                             "KHR_materials_diffuse_transmission", "SHOWROOM_materials_subsurface"};
  return s;
}

void check_gltf_schema(const nlohmann::json& doc) {
  check_object(doc, "glTF", "");
  auto req = doc.find("extensionsRequired");
  if (req == doc.end()) return;
  const auto& ok = supported_extensions();
  for (size_t i = 0; i < req->size(); ++i) {
    std::string name = (*req)[i];
    if (std::find(ok.begin(), ok.end(), name) != ok.end()) continue;
    std::string list;
    for (auto& s : ok) list += (list.empty() ? "" : ", ") + s;
    fail("/extensionsRequired/" + std::to_string(i),
         "the asset requires " + quote(name) + ", which showroomd cannot draw; it draws " + list);
  }
}

}  // namespace showroom::scene
