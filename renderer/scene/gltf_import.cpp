#include "scene/gltf_import.h"

#include <tiny_gltf.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "core/memory_budget.h"
#include "core/errors.h"
#include "scene/gltf_schema.h"
#include "scene/tangents.h"

namespace showroom::scene {


namespace {

std::string idx(const char* kind, size_t i) { return std::string(kind) + "[" + std::to_string(i) + "]"; }

bool finite(float f) { return std::isfinite(f); }
template <int N>
bool finite(const glm::vec<N, float>& v) {
  for (int i = 0; i < N; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// ---- file and image callbacks: the bundle is the only filesystem -----------------------------

struct LoadContext {
  const Bundle* bundle;
  const RenderLimits* limits;
  MemoryBudget* budget;
  std::string refusal;
  std::string budget_refusal;  // a 413, not a 422: the image is fine, the limit is smaller  // why a uri was refused; tinygltf's own message is less precise
};

bool fs_exists(const std::string& path, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  try {
    return ctx->bundle->files.count(Bundle::resolve_uri(path)) > 0;
  } catch (const RenderError& p) {
    ctx->refusal = p.what();
    return false;
  }
}
std::string fs_expand(const std::string& path, void*) { return path; }
bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  try {
    auto it = ctx->bundle->files.find(Bundle::resolve_uri(path));
    if (it == ctx->bundle->files.end()) {
      ctx->refusal = "uri " + quote(path) + " names a file that is not in the bundle";
      if (err) *err = ctx->refusal;
      return false;
    }
    *out = it->second;
    return true;
  } catch (const RenderError& p) {
    ctx->refusal = p.what();
    if (err) *err = p.what();
    return false;
  }
}
bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "showroomd never writes files for a scene";
  return false;
}

// Decodes PNG and JPEG with OpenImageIO from memory, checking the size limit first.
bool load_image(tinygltf::Image* image, const int image_idx, std::string* err, std::string*, int, int,
                const unsigned char* bytes, int size, void* user) {
  auto* ctx = static_cast<LoadContext*>(user);
  std::string who = idx("images", image_idx);
  auto fail = [&](const std::string& m) {
    if (err) *err += who + ": " + m + "\n";
    ctx->refusal = who + ": " + m;
    return false;
  };
  if (size < 8) return fail("image data is empty or truncated");
  const char* ext = nullptr;
  if (bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' && bytes[3] == 'G') ext = "png";
  else if (bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) ext = "jpg";
  if (!ext) return fail("not a PNG or JPEG image (mimeType " + quote(image->mimeType) + "); showroomd decodes PNG and JPEG");
  OIIO::Filesystem::IOMemReader reader(bytes, size_t(size));
  auto in = OIIO::ImageInput::open(std::string("texture.") + ext, nullptr, &reader);
  if (!in) return fail(std::string("cannot decode the ") + ext + " data: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  int max = ctx->limits->max_texture_size;
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    return fail("image has no pixels");
  if (spec.width > max || spec.height > max)
    return fail("image is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                ", larger than the texture limit " + std::to_string(max) + " (--max-texture-size)");
  int nc = std::min(spec.nchannels, 4);
  // The decoded channels, their RGBA8 copy, and on upload a staging copy and the mip chain (4/3).
  uint64_t px = uint64_t(spec.width) * uint64_t(spec.height);
  try {
    ctx->budget->charge(px * uint64_t(nc + 4 + 4) + px * 16 / 3,
                        who + " (" + std::to_string(spec.width) + "x" + std::to_string(spec.height) + ", decoded)");
  } catch (const RenderError& p) {
    ctx->budget_refusal = p.what();
    return fail(p.what());
  }
  std::vector<uint8_t> src(size_t(spec.width) * spec.height * nc);
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::UINT8, src.data()))
    return fail("cannot decode the pixels: " + in->geterror());
  size_t n = size_t(spec.width) * spec.height;
  image->image.resize(n * 4);
  for (size_t i = 0; i < n; ++i) {
    const uint8_t* s = &src[i * nc];
    uint8_t* d = &image->image[i * 4];
    if (nc == 1) d[0] = d[1] = d[2] = s[0], d[3] = 255;
    else if (nc == 2) d[0] = d[1] = d[2] = s[0], d[3] = s[1];
    else d[0] = s[0], d[1] = s[1], d[2] = s[2], d[3] = nc == 4 ? s[3] : 255;
  }
  image->width = spec.width;
  image->height = spec.height;
  image->component = 4;
  image->bits = 8;
  image->pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
  return true;
}

// ---- checked accessor reads -------------------------------------------------------------------

class Accessors {
 public:
  Accessors(const tinygltf::Model& m, MemoryBudget& budget) : m_(m), budget_(budget) {}

  // Reads an accessor as `components` floats per element, converting normalized integers.
  std::vector<float> floats(int index, int components, const std::string& use) const {
    const tinygltf::Accessor& a = get(index, use);
    std::string who = idx("accessors", index) + " (" + use + ")";
    int nc = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (nc != components)
      throw invalid_scene(who + " has " + std::to_string(nc) + " components per element; " +
                          std::to_string(components) + " expected");
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !a.normalized &&
        a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)
      throw invalid_scene(who + " must be float or normalized integers");
    Ranges r = ranges(a, who);  // bounds first: the count is untrusted
    std::vector<float> out = allocate<float>(a, nc, who);
    auto convert = [&](const uint8_t* p, int ct, bool normalized) -> float {
      switch (ct) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, p, 4); return f; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0f : float(p[0]);
        case TINYGLTF_COMPONENT_TYPE_BYTE: return normalized ? std::max(int8_t(p[0]) / 127.0f, -1.0f) : float(int8_t(p[0]));
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0f : float(v); }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0f, -1.0f) : float(v); }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t v; std::memcpy(&v, p, 4); return float(v); }
        default: return 0.0f;
      }
    };
    visit(a, r, [&](size_t e, const uint8_t* p, int ct, size_t csize) {
      for (int c = 0; c < nc; ++c) out[e * nc + c] = convert(p + c * csize, ct, a.normalized || ct == TINYGLTF_COMPONENT_TYPE_FLOAT);
    });
    return out;
  }

  // Reads an integer accessor (indices, joints) as uint32 per component.
  std::vector<uint32_t> uints(int index, int components, const std::string& use) const {
    const tinygltf::Accessor& a = get(index, use);
    std::string who = idx("accessors", index) + " (" + use + ")";
    int nc = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (nc != components)
      throw invalid_scene(who + " has " + std::to_string(nc) + " components per element; " +
                          std::to_string(components) + " expected");
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      throw invalid_scene(who + " must hold unsigned integers (componentType 5121, 5123 or 5125)");
    Ranges r = ranges(a, who);
    std::vector<uint32_t> out = allocate<uint32_t>(a, nc, who);
    visit(a, r, [&](size_t e, const uint8_t* p, int ct, size_t csize) {
      for (int c = 0; c < nc; ++c) {
        const uint8_t* q = p + c * csize;
        uint32_t v = 0;
        if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) v = q[0];
        else if (ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) { uint16_t s; std::memcpy(&s, q, 2); v = s; }
        else std::memcpy(&v, q, 4);
        out[e * nc + c] = v;
      }
    });
    return out;
  }

  int components(int index, const std::string& use) const {
    return tinygltf::GetNumComponentsInType(uint32_t(get(index, use).type));
  }

 private:
  const tinygltf::Accessor& get(int index, const std::string& use) const {
    if (index < 0 || size_t(index) >= m_.accessors.size())
      throw invalid_scene(use + " names accessors[" + std::to_string(index) + "], but the asset has " +
                          std::to_string(m_.accessors.size()) + " accessors");
    const tinygltf::Accessor& a = m_.accessors[index];
    if (a.count == 0) throw invalid_scene(idx("accessors", index) + " (" + use + ") has count 0");
    return a;
  }

  // Checks that `count` elements of `elem` bytes, `stride` apart (0: the view's stride or packed),
  // from `offset` lie inside bufferView `view_index`, and returns its first byte. Overflow-safe:
  // counts come from the file.
  const uint8_t* view_range(int view_index, uint64_t offset, uint64_t stride, uint64_t count, uint64_t elem,
                            const std::string& who, uint64_t* out_stride) const {
    if (view_index < 0 || size_t(view_index) >= m_.bufferViews.size())
      throw invalid_scene(who + " names bufferViews[" + std::to_string(view_index) + "], but the asset has " +
                          std::to_string(m_.bufferViews.size()));
    const tinygltf::BufferView& v = m_.bufferViews[view_index];
    std::string vwho = idx("bufferViews", view_index);
    if (v.buffer < 0 || size_t(v.buffer) >= m_.buffers.size())
      throw invalid_scene(vwho + " names buffers[" + std::to_string(v.buffer) + "], which does not exist");
    const auto& data = m_.buffers[v.buffer].data;
    if (uint64_t(v.byteOffset) > data.size() || uint64_t(v.byteLength) > data.size() - uint64_t(v.byteOffset))
      throw invalid_scene(vwho + " spans bytes " + std::to_string(v.byteOffset) + ".." +
                          std::to_string(uint64_t(v.byteOffset) + v.byteLength) + " but buffers[" +
                          std::to_string(v.buffer) + "] holds " + std::to_string(data.size()) + " bytes");
    uint64_t s = stride ? stride : (v.byteStride ? v.byteStride : elem);
    if (s < elem)
      throw invalid_scene(vwho + " has byteStride " + std::to_string(s) + ", smaller than the " + std::to_string(elem) +
                          "-byte elements of " + who);
    uint64_t len = v.byteLength;
    if (offset > len || elem > len - offset || count - 1 > (len - offset - elem) / s)
      throw invalid_scene(who + " reads " + std::to_string(count) + " elements of " + std::to_string(elem) +
                          " bytes from byte " + std::to_string(offset) + " of " + vwho + ", which is " +
                          std::to_string(len) + " bytes long");
    *out_stride = s;
    return data.data() + v.byteOffset;
  }

  // Where an accessor's elements and sparse substitutions are, all checked.
  struct Ranges {
    const uint8_t* base = nullptr;  // null: no bufferView, all zeros before sparse
    uint64_t stride = 0;
    const uint8_t* sparse_indices = nullptr;
    const uint8_t* sparse_values = nullptr;
    int index_size = 0;
  };

  Ranges ranges(const tinygltf::Accessor& a, const std::string& who) const {
    int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
    int nc = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    if (csize <= 0 || nc <= 0) throw invalid_scene(who + " has an invalid componentType or type");
    uint64_t elem = uint64_t(csize) * nc;
    Ranges r;
    if (a.bufferView >= 0) r.base = view_range(a.bufferView, a.byteOffset, 0, a.count, elem, who, &r.stride) + a.byteOffset;
    if (a.sparse.isSparse) {
      const auto& sp = a.sparse;
      if (sp.count <= 0 || size_t(sp.count) > a.count)
        throw invalid_scene(who + ": sparse.count " + std::to_string(sp.count) + " is not in 1.." + std::to_string(a.count));
      int ict = sp.indices.componentType;
      r.index_size = tinygltf::GetComponentSizeInBytes(uint32_t(ict));
      if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
        throw invalid_scene(who + ": sparse.indices.componentType must be unsigned");
      uint64_t istride, vstride;
      r.sparse_indices = view_range(sp.indices.bufferView, sp.indices.byteOffset, uint64_t(r.index_size),
                                    uint64_t(sp.count), uint64_t(r.index_size), who + " sparse.indices", &istride) +
                         sp.indices.byteOffset;
      r.sparse_values = view_range(sp.values.bufferView, sp.values.byteOffset, elem, uint64_t(sp.count), elem,
                                   who + " sparse.values", &vstride) +
                        sp.values.byteOffset;
    }
    return r;
  }

  // The output vector, charged to the budget before it exists: a buffer-less accessor (all
  // zeros) may claim any count at no cost in the file. Twice: callers copy it into vectors.
  template <class V>
  std::vector<V> allocate(const tinygltf::Accessor& a, int nc, const std::string& who) const {
    uint64_t n = mul_sat(a.count, uint64_t(nc));
    budget_.charge(mul_sat(n, 2 * sizeof(V)), who + " (" + std::to_string(a.count) + " elements)");
    return std::vector<V>(size_t(n), V(0));
  }

  template <class F>
  void visit(const tinygltf::Accessor& a, const Ranges& r, F&& f) const {
    size_t csize = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType)));
    size_t elem = csize * size_t(tinygltf::GetNumComponentsInType(uint32_t(a.type)));
    if (r.base)
      for (size_t e = 0; e < a.count; ++e) f(e, r.base + e * r.stride, a.componentType, csize);
    if (!r.sparse_indices) return;  // without a bufferView or sparse: all zeros, as the spec says
    for (int i = 0; i < a.sparse.count; ++i) {
      const uint8_t* p = r.sparse_indices + size_t(i) * r.index_size;
      uint32_t target = 0;
      if (r.index_size == 1) target = p[0];
      else if (r.index_size == 2) { uint16_t s; std::memcpy(&s, p, 2); target = s; }
      else std::memcpy(&target, p, 4);
      if (target >= a.count)
        throw invalid_scene(idx("accessors", size_t(&a - m_.accessors.data())) + ": sparse index " + std::to_string(target) +
                            " is out of range (count " + std::to_string(a.count) + ")");
      f(target, r.sparse_values + size_t(i) * elem, a.componentType, csize);
    }
  }

  const tinygltf::Model& m_;
  MemoryBudget& budget_;
};

template <int N>
std::vector<glm::vec<N, float>> as_vecs(const std::vector<float>& f) {
  std::vector<glm::vec<N, float>> out(f.size() / N);
  std::memcpy(out.data(), f.data(), out.size() * sizeof(out[0]));
  return out;
}

// ---- nodes --------------------------------------------------------------------------------------

glm::mat4 local_matrix(const tinygltf::Node& n, size_t i) {
  glm::mat4 m(1.0f);
  if (n.matrix.size() == 16) {
    for (int k = 0; k < 16; ++k) glm::value_ptr(m)[k] = float(n.matrix[k]);
  } else {
    glm::vec3 t(0.0f), s(1.0f);
    glm::quat r(1.0f, 0.0f, 0.0f, 0.0f);
    if (n.translation.size() == 3) t = glm::vec3(n.translation[0], n.translation[1], n.translation[2]);
    if (n.scale.size() == 3) s = glm::vec3(n.scale[0], n.scale[1], n.scale[2]);
    if (n.rotation.size() == 4) {
      r = glm::quat(float(n.rotation[3]), float(n.rotation[0]), float(n.rotation[1]), float(n.rotation[2]));
      float len = glm::length(r);
      if (!(len > 1e-8f) || !std::isfinite(len)) throw invalid_scene(idx("nodes", i) + ".rotation is not a valid quaternion");
      r /= len;
    }
    m = glm::translate(glm::mat4(1.0f), t) * glm::mat4_cast(r) * glm::scale(glm::mat4(1.0f), s);
  }
  for (int k = 0; k < 16; ++k)
    if (!std::isfinite(glm::value_ptr(m)[k])) throw invalid_scene(idx("nodes", i) + " has a transform with NaN or Inf");
  return m;
}

struct NodeWalk {
  std::vector<glm::mat4> world;
  std::vector<int> order;  // visited nodes, parents before children
};

// Checks that the nodes form a forest (child indices in range, one parent each, no cycle) and
// computes world matrices, parents before children.
NodeWalk walk_nodes(const tinygltf::Model& m) {
  size_t n = m.nodes.size();
  std::vector<int> parent(n, -1);
  std::string second_parent;  // reported after cycles, which explain two parents when present
  for (size_t i = 0; i < n; ++i) {
    for (int c : m.nodes[i].children) {
      if (c < 0 || size_t(c) >= n)
        throw invalid_scene(idx("nodes", i) + ".children names nodes[" + std::to_string(c) + "], which does not exist");
      if (parent[c] >= 0 && size_t(parent[c]) != i && second_parent.empty())
        second_parent = idx("nodes", c) + " has two parents, nodes[" + std::to_string(parent[c]) + "] and nodes[" +
                        std::to_string(i) + "]; glTF nodes form a forest";
      parent[c] = int(i);
    }
  }
  // A cycle, reached from a root or not, is a parent chain longer than the node count.
  for (size_t i = 0; i < n; ++i) {
    size_t steps = 0;
    for (int p = parent[i]; p >= 0; p = parent[p])
      if (++steps > n) throw invalid_scene(idx("nodes", i) + " is part of a node cycle");
  }
  if (!second_parent.empty()) throw invalid_scene(second_parent);

  std::vector<int> roots;
  if (!m.scenes.empty()) {
    int s = m.defaultScene >= 0 ? m.defaultScene : 0;
    if (size_t(s) >= m.scenes.size()) throw invalid_scene("scene " + std::to_string(s) + " does not exist");
    for (int r : m.scenes[s].nodes) {
      if (r < 0 || size_t(r) >= n)
        throw invalid_scene(idx("scenes", s) + ".nodes names nodes[" + std::to_string(r) + "], which does not exist");
      if (parent[r] >= 0) throw invalid_scene(idx("scenes", s) + " lists nodes[" + std::to_string(r) + "] as a root, but it has a parent");
      roots.push_back(r);
    }
  } else {
    for (size_t i = 0; i < n; ++i)
      if (parent[i] < 0) roots.push_back(int(i));
  }
  // The checks above make this a forest: a plain depth-first walk visits each node once.
  NodeWalk w;
  w.world.assign(n, glm::mat4(1.0f));
  std::vector<bool> seen(n, false);  // a scene may list a root twice
  std::vector<int> stack;
  for (int r : roots) {
    if (seen[r]) continue;
    seen[r] = true;
    w.world[r] = local_matrix(m.nodes[r], r);
    stack.push_back(r);
    while (!stack.empty()) {
      int node = stack.back();
      stack.pop_back();
      w.order.push_back(node);
      const auto& children = m.nodes[node].children;
      for (auto it = children.rbegin(); it != children.rend(); ++it) {  // reversed: visited in glTF order
        w.world[*it] = w.world[node] * local_matrix(m.nodes[*it], *it);
        stack.push_back(*it);
      }
    }
  }
  return w;
}

// ---- materials ----------------------------------------------------------------------------------

double ext_number(const tinygltf::ExtensionMap& ext, const char* name, const char* key, double fallback) {
  auto it = ext.find(name);
  if (it == ext.end() || !it->second.IsObject() || !it->second.Has(key)) return fallback;
  const auto& v = it->second.Get(key);
  return v.IsNumber() ? v.GetNumberAsDouble() : fallback;
}

TextureRef texture_ref(const tinygltf::Model& m, int texture, int texcoord, const tinygltf::ExtensionMap& ext,
                       const std::string& who, std::vector<std::string>& warnings) {
  TextureRef ref;
  if (texture < 0) return ref;
  if (size_t(texture) >= m.textures.size())
    throw invalid_scene(who + " names textures[" + std::to_string(texture) + "], but the asset has " +
                        std::to_string(m.textures.size()));
  const auto& t = m.textures[texture];
  if (t.source < 0) {
    warnings.push_back(idx("textures", texture) + " has no PNG/JPEG source; the slot is left empty");
    return ref;
  }
  if (size_t(t.source) >= m.images.size())
    throw invalid_scene(idx("textures", texture) + " names images[" + std::to_string(t.source) + "], which does not exist");
  if (t.sampler >= 0 && size_t(t.sampler) >= m.samplers.size())
    throw invalid_scene(idx("textures", texture) + " names samplers[" + std::to_string(t.sampler) + "], which does not exist");
  ref.image = t.source;
  ref.sampler = t.sampler;
  ref.texcoord = texcoord;
  auto it = ext.find("KHR_texture_transform");
  if (it != ext.end() && it->second.IsObject()) {
    const auto& tt = it->second;
    glm::vec2 offset(0.0f), scale(1.0f);
    float rotation = 0.0f;
    auto vec2 = [&](const char* key, glm::vec2& out) {
      if (tt.Has(key) && tt.Get(key).IsArray() && tt.Get(key).ArrayLen() == 2)
        out = glm::vec2(tt.Get(key).Get(0).GetNumberAsDouble(), tt.Get(key).Get(1).GetNumberAsDouble());
    };
    vec2("offset", offset);
    vec2("scale", scale);
    if (tt.Has("rotation") && tt.Get("rotation").IsNumber()) rotation = float(tt.Get("rotation").GetNumberAsDouble());
    if (tt.Has("texCoord") && tt.Get("texCoord").IsInt()) ref.texcoord = tt.Get("texCoord").GetNumberAsInt();
    if (!finite(offset) || !finite(scale) || !std::isfinite(rotation))
      throw invalid_scene(who + ".extensions.KHR_texture_transform has NaN or Inf");
    // translation * rotation * scale, column-major as the extension's GLSL writes it.
    glm::mat3 T(1, 0, 0, 0, 1, 0, offset.x, offset.y, 1);
    glm::mat3 R(std::cos(rotation), std::sin(rotation), 0, -std::sin(rotation), std::cos(rotation), 0, 0, 0, 1);
    glm::mat3 S(scale.x, 0, 0, 0, scale.y, 0, 0, 0, 1);
    ref.transform = T * R * S;
  }
  if (ref.texcoord < 0 || ref.texcoord > 1) {
    warnings.push_back(who + " uses TEXCOORD_" + std::to_string(ref.texcoord) + "; showroomd reads sets 0 and 1, using 0");
    ref.texcoord = 0;
  }
  return ref;
}

Material convert_material(const tinygltf::Model& m, size_t i, std::vector<std::string>& warnings) {
  const auto& g = m.materials[i];
  std::string who = idx("materials", i);
  Material out;
  out.name = g.name.empty() ? who : g.name;
  const auto& pbr = g.pbrMetallicRoughness;
  if (pbr.baseColorFactor.size() == 4)
    out.base_color = glm::vec4(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2], pbr.baseColorFactor[3]);
  out.metallic = float(pbr.metallicFactor);
  out.roughness = float(pbr.roughnessFactor);
  if (g.emissiveFactor.size() == 3) out.emissive = glm::vec3(g.emissiveFactor[0], g.emissiveFactor[1], g.emissiveFactor[2]);
  out.emissive *= float(ext_number(g.extensions, "KHR_materials_emissive_strength", "emissiveStrength", 1.0));
  out.normal_scale = float(g.normalTexture.scale);
  out.occlusion_strength = float(g.occlusionTexture.strength);
  out.alpha_cutoff = float(g.alphaCutoff);
  out.double_sided = g.doubleSided;
  if (g.alphaMode == "MASK") out.alpha_mode = AlphaMode::mask;
  else if (g.alphaMode == "BLEND") out.alpha_mode = AlphaMode::blend;
  else if (g.alphaMode != "OPAQUE" && !g.alphaMode.empty())
    throw invalid_scene(who + ".alphaMode " + quote(g.alphaMode) + " is not OPAQUE, MASK or BLEND");
  if (!finite(out.base_color) || !finite(out.emissive) || !finite(out.metallic) || !finite(out.roughness) ||
      !finite(out.normal_scale) || !finite(out.occlusion_strength) || !finite(out.alpha_cutoff))
    throw invalid_scene(who + " has a factor that is NaN or Inf");
  if (glm::any(glm::lessThan(out.emissive, glm::vec3(0.0f)))) throw invalid_scene(who + ".emissiveFactor is negative");
  out.base_color = glm::clamp(out.base_color, glm::vec4(0.0f), glm::vec4(1.0f));
  out.metallic = std::clamp(out.metallic, 0.0f, 1.0f);
  out.roughness = std::clamp(out.roughness, 0.0f, 1.0f);
  out.textures[base_color] = texture_ref(m, pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                         pbr.baseColorTexture.extensions, who + ".pbrMetallicRoughness.baseColorTexture", warnings);
  out.textures[metallic_roughness] =
      texture_ref(m, pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                  pbr.metallicRoughnessTexture.extensions, who + ".pbrMetallicRoughness.metallicRoughnessTexture", warnings);
  out.textures[normal] = texture_ref(m, g.normalTexture.index, g.normalTexture.texCoord, g.normalTexture.extensions,
                                     who + ".normalTexture", warnings);
  out.textures[occlusion] = texture_ref(m, g.occlusionTexture.index, g.occlusionTexture.texCoord,
                                        g.occlusionTexture.extensions, who + ".occlusionTexture", warnings);
  out.textures[emissive] = texture_ref(m, g.emissiveTexture.index, g.emissiveTexture.texCoord, g.emissiveTexture.extensions,
                                       who + ".emissiveTexture", warnings);
  return out;
}

// ---- primitives ---------------------------------------------------------------------------------

struct Geometry {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec4> tangents, colors;
  std::vector<glm::vec2> uv0, uv1;
  std::vector<glm::uvec4> joints;
  std::vector<glm::vec4> weights;
  std::vector<uint32_t> indices;  // triangle list
};

std::vector<uint32_t> triangulate(int mode, const std::vector<uint32_t>& in, const std::string& who,
                                  std::vector<std::string>& warnings) {
  std::vector<uint32_t> out;
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    out = in;
    if (out.size() % 3) {
      warnings.push_back(who + ": " + std::to_string(out.size() % 3) + " trailing indices do not form a triangle and were dropped");
      out.resize(out.size() - out.size() % 3);
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 0; i + 2 < in.size(); ++i) {
      if (i % 2 == 0) out.insert(out.end(), {in[i], in[i + 1], in[i + 2]});
      else out.insert(out.end(), {in[i + 1], in[i], in[i + 2]});
    }
  } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
    for (size_t i = 1; i + 1 < in.size(); ++i) out.insert(out.end(), {in[0], in[i], in[i + 1]});
  }
  return out;
}

void check_finite_positions(const std::vector<glm::vec3>& p, const std::string& who) {
  for (size_t i = 0; i < p.size(); ++i)
    if (!finite(p[i]))
      throw invalid_scene(who + " POSITION element " + std::to_string(i) + " is NaN or Inf");
}

// Replaces missing, zero-length or non-finite normals with area-weighted face normals.
void repair_normals(Geometry& g, const std::string& who, std::vector<std::string>& warnings) {
  std::vector<glm::vec3> face(g.positions.size(), glm::vec3(0.0f));
  for (size_t t = 0; t + 2 < g.indices.size(); t += 3) {
    uint32_t a = g.indices[t], b = g.indices[t + 1], c = g.indices[t + 2];
    glm::vec3 n = glm::cross(g.positions[b] - g.positions[a], g.positions[c] - g.positions[a]);
    if (!finite(n)) continue;
    face[a] += n;
    face[b] += n;
    face[c] += n;
  }
  size_t repaired = 0;
  bool had = !g.normals.empty();
  g.normals.resize(g.positions.size(), glm::vec3(0.0f));
  for (size_t i = 0; i < g.normals.size(); ++i) {
    glm::vec3 n = g.normals[i];
    float len = glm::length(n);
    if (finite(n) && len > 1e-12f && std::isfinite(len)) {
      g.normals[i] = n / len;
      continue;
    }
    float fl = glm::length(face[i]);
    g.normals[i] = (fl > 0.0f && std::isfinite(fl)) ? face[i] / fl : glm::vec3(0.0f, 1.0f, 0.0f);
    ++repaired;
  }
  if (had && repaired)
    warnings.push_back(who + ": " + std::to_string(repaired) +
                       " zero-length or non-finite normals replaced by face normals");
}

template <int N>
void repair_finite(std::vector<glm::vec<N, float>>& v, glm::vec<N, float> fallback, const std::string& what,
                   std::vector<std::string>& warnings) {
  size_t bad = 0;
  for (auto& x : v)
    if (!finite(x)) x = fallback, ++bad;
  if (bad) warnings.push_back(what + ": " + std::to_string(bad) + " NaN or Inf values replaced");
}

// glTF's "flat shading" for a primitive without normals: every triangle gets its own vertices.
void unweld(Geometry& g) {
  Geometry u;
  for (uint32_t i : g.indices) {
    u.positions.push_back(g.positions[i]);
    if (!g.tangents.empty()) u.tangents.push_back(g.tangents[i]);
    if (!g.colors.empty()) u.colors.push_back(g.colors[i]);
    if (!g.uv0.empty()) u.uv0.push_back(g.uv0[i]);
    if (!g.uv1.empty()) u.uv1.push_back(g.uv1[i]);
    if (!g.joints.empty()) u.joints.push_back(g.joints[i]);
    if (!g.weights.empty()) u.weights.push_back(g.weights[i]);
  }
  u.indices.resize(u.positions.size());
  for (size_t i = 0; i < u.indices.size(); ++i) u.indices[i] = uint32_t(i);
  g = std::move(u);
}

class Importer {
 public:
  Importer(tinygltf::Model& m, const RenderLimits& limits, MemoryBudget& budget)
      : m_(m), acc_(m, budget), limits_(limits), budget_(budget) {}

  Scene run() {
    NodeWalk walk = walk_nodes(m_);
    for (size_t i = 0; i < m_.materials.size(); ++i) scene_.materials.push_back(convert_material(m_, i, scene_.warnings));
    for (auto& img : m_.images) {
      ImageData d;
      d.name = img.name;
      d.width = uint32_t(std::max(img.width, 0));
      d.height = uint32_t(std::max(img.height, 0));
      d.rgba8 = std::move(img.image);  // charged once, when decoded
      scene_.images.push_back(std::move(d));
    }
    for (const auto& s : m_.samplers) {
      Sampler o;
      if (s.magFilter > 0) o.mag_filter = s.magFilter;
      if (s.minFilter > 0) o.min_filter = s.minFilter;
      o.wrap_s = s.wrapS;
      o.wrap_t = s.wrapT;
      scene_.samplers.push_back(o);
    }
    cameras();
    variants();
    for (size_t i = 0; i < m_.nodes.size(); ++i) scene_.node_names.push_back(m_.nodes[i].name.empty() ? idx("nodes", i) : m_.nodes[i].name);
    for (int n : walk.order) {
      const auto& node = m_.nodes[n];
      if (node.camera >= 0) {
        if (size_t(node.camera) >= m_.cameras.size())
          throw invalid_scene(idx("nodes", n) + ".camera names cameras[" + std::to_string(node.camera) + "], which does not exist");
        Camera& cam = scene_.cameras[node.camera];
        if (!cam.placed) {  // the first node that uses a camera places it
          cam.world = walk.world[n];
          cam.placed = true;
        }
      }
      light(node, n, walk.world[n]);
      if (node.mesh >= 0) mesh(node, n, walk);
    }
    if (scene_.draws.empty()) throw invalid_scene("the scene draws nothing: no node of the default scene has a triangle mesh");
    return std::move(scene_);
  }

 private:
  // KHR_materials_variants: the root's variant names.
  void variants() {
    auto it = m_.extensions.find("KHR_materials_variants");
    if (it == m_.extensions.end()) return;
    const auto& v = it->second;
    if (!v.Has("variants") || !v.Get("variants").IsArray())
      throw invalid_scene("extensions.KHR_materials_variants needs a 'variants' array");
    const auto& list = v.Get("variants");
    for (size_t i = 0; i < list.ArrayLen(); ++i) {
      const auto& e = list.Get(int(i));
      if (!e.IsObject() || !e.Has("name") || !e.Get("name").IsString())
        throw invalid_scene("extensions.KHR_materials_variants.variants[" + std::to_string(i) + "] needs a name");
      std::string name = e.Get("name").Get<std::string>();
      if (scene_.variant_index(name) >= 0)
        throw invalid_scene("extensions.KHR_materials_variants names variant " + quote(name) + " twice");
      scene_.variants.push_back(name);
    }
  }

  // A primitive's KHR_materials_variants mappings, checked against the variants and materials.
  std::vector<std::pair<uint32_t, uint32_t>> variant_mappings(const tinygltf::Primitive& prim, const std::string& who) {
    std::vector<std::pair<uint32_t, uint32_t>> out;
    auto it = prim.extensions.find("KHR_materials_variants");
    if (it == prim.extensions.end()) return out;
    std::string w = who + ".extensions.KHR_materials_variants";
    const auto& v = it->second;
    if (!v.Has("mappings") || !v.Get("mappings").IsArray()) throw invalid_scene(w + " needs a 'mappings' array");
    const auto& maps = v.Get("mappings");
    for (size_t i = 0; i < maps.ArrayLen(); ++i) {
      const auto& m = maps.Get(int(i));
      std::string wi = w + ".mappings[" + std::to_string(i) + "]";
      if (!m.IsObject() || !m.Has("material") || !m.Get("material").IsInt() || !m.Has("variants") ||
          !m.Get("variants").IsArray())
        throw invalid_scene(wi + " needs 'material' and 'variants'");
      int mat = m.Get("material").GetNumberAsInt();
      if (mat < 0 || size_t(mat) >= m_.materials.size())
        throw invalid_scene(wi + ".material names materials[" + std::to_string(mat) + "], which does not exist");
      const auto& vs = m.Get("variants");
      for (size_t k = 0; k < vs.ArrayLen(); ++k) {
        int vi = vs.Get(int(k)).IsInt() ? vs.Get(int(k)).GetNumberAsInt() : -1;
        if (vi < 0 || size_t(vi) >= scene_.variants.size())
          throw invalid_scene(wi + ".variants[" + std::to_string(k) + "] is not one of the " +
                              std::to_string(scene_.variants.size()) + " variants");
        for (auto& [ov, om] : out)
          if (int(ov) == vi) throw invalid_scene(wi + " maps variant " + std::to_string(vi) + " a second time");
        out.push_back({uint32_t(vi), uint32_t(mat)});
      }
    }
    return out;
  }

  void cameras() {
    for (size_t i = 0; i < m_.cameras.size(); ++i) {
      const auto& c = m_.cameras[i];
      std::string who = idx("cameras", i);
      Camera out;
      out.name = c.name.empty() ? who : c.name;
      if (c.type == "orthographic") {
        out.orthographic = true;
        out.xmag = float(c.orthographic.xmag);
        out.ymag = float(c.orthographic.ymag);
        out.znear = float(c.orthographic.znear);
        out.zfar = float(c.orthographic.zfar);
        if (!(out.xmag != 0 && out.ymag != 0 && std::isfinite(out.xmag) && std::isfinite(out.ymag)))
          throw invalid_scene(who + ".orthographic xmag and ymag must be finite and non-zero");
        if (!(out.znear >= 0 && out.zfar > out.znear && std::isfinite(out.zfar)))
          throw invalid_scene(who + ".orthographic needs 0 <= znear < zfar, finite");
      } else if (c.type == "perspective") {
        out.yfov = float(c.perspective.yfov);
        out.aspect = float(c.perspective.aspectRatio);
        out.znear = float(c.perspective.znear);
        out.zfar = float(c.perspective.zfar);
        if (!(out.yfov > 0 && out.yfov < 3.14159f)) throw invalid_scene(who + ".perspective.yfov must be in (0, pi) radians");
        if (!(out.znear > 0 && std::isfinite(out.znear))) throw invalid_scene(who + ".perspective.znear must be positive");
        if (!(out.zfar == 0 || (out.zfar > out.znear && std::isfinite(out.zfar))))
          throw invalid_scene(who + ".perspective.zfar must be greater than znear");
        if (!(out.aspect >= 0 && std::isfinite(out.aspect))) throw invalid_scene(who + ".perspective.aspectRatio is invalid");
      } else {
        throw invalid_scene(who + ".type " + quote(c.type) + " is not perspective or orthographic");
      }
      scene_.cameras.push_back(out);
    }
  }

  void light(const tinygltf::Node& node, int n, const glm::mat4& world) {
    auto it = node.extensions.find("KHR_lights_punctual");
    if (it == node.extensions.end() || !it->second.IsObject() || !it->second.Has("light")) return;
    int li = it->second.Get("light").IsInt() ? it->second.Get("light").GetNumberAsInt() : -1;
    std::string who = idx("nodes", n) + ".extensions.KHR_lights_punctual";
    if (li < 0 || size_t(li) >= m_.lights.size())
      throw invalid_scene(who + " names light " + std::to_string(li) + ", but the asset defines " + std::to_string(m_.lights.size()));
    const auto& l = m_.lights[li];
    Light out;
    if (l.type == "directional") out.type = LightType::directional;
    else if (l.type == "point") out.type = LightType::point;
    else if (l.type == "spot") out.type = LightType::spot;
    else throw invalid_scene("KHR_lights_punctual light " + std::to_string(li) + " has unknown type " + quote(l.type));
    if (l.color.size() == 3) out.color = glm::vec3(l.color[0], l.color[1], l.color[2]);
    out.intensity = float(l.intensity);
    out.range = float(l.range);
    out.inner_cone = float(l.spot.innerConeAngle);
    out.outer_cone = float(l.spot.outerConeAngle);
    if (!finite(out.color) || !std::isfinite(out.intensity) || out.intensity < 0 || !std::isfinite(out.range) || out.range < 0)
      throw invalid_scene("KHR_lights_punctual light " + std::to_string(li) + " has a negative, NaN or Inf colour, intensity or range");
    if (out.type == LightType::spot && !(out.inner_cone >= 0 && out.inner_cone < out.outer_cone && out.outer_cone <= 1.5708f))
      throw invalid_scene("KHR_lights_punctual light " + std::to_string(li) + " needs 0 <= innerConeAngle < outerConeAngle <= pi/2");
    out.position = glm::vec3(world[3]);
    glm::vec3 d = glm::mat3(world) * glm::vec3(0, 0, -1);
    float len = glm::length(d);
    out.direction = len > 1e-12f ? d / len : glm::vec3(0, 0, -1);
    scene_.lights.push_back(out);
  }

  uint32_t material_index(int m) {
    if (m >= 0) {
      if (size_t(m) >= scene_.materials.size())
        throw invalid_scene("a primitive names materials[" + std::to_string(m) + "], which does not exist");
      return uint32_t(m);
    }
    if (default_material_ < 0) {
      Material d;
      d.name = "default";
      d.metallic = 0.0f;
      d.roughness = 0.5f;
      default_material_ = int(scene_.materials.size());
      scene_.materials.push_back(d);
    }
    return uint32_t(default_material_);
  }

  void mesh(const tinygltf::Node& node, int n, const NodeWalk& walk) {
    if (size_t(node.mesh) >= m_.meshes.size())
      throw invalid_scene(idx("nodes", n) + ".mesh names meshes[" + std::to_string(node.mesh) + "], which does not exist");
    const auto& mesh = m_.meshes[node.mesh];
    for (size_t p = 0; p < mesh.primitives.size(); ++p)
      primitive(mesh, node.mesh, p, node, n, walk);
  }

  void primitive(const tinygltf::Mesh& mesh, int mi, size_t pi, const tinygltf::Node& node, int n, const NodeWalk& walk) {
    const auto& prim = mesh.primitives[pi];
    std::string who = idx("meshes", mi) + ".primitives[" + std::to_string(pi) + "]";
    if (prim.mode == TINYGLTF_MODE_POINTS || prim.mode == TINYGLTF_MODE_LINE || prim.mode == TINYGLTF_MODE_LINE_LOOP ||
        prim.mode == TINYGLTF_MODE_LINE_STRIP) {
      scene_.warnings.push_back(who + ": mode " + std::to_string(prim.mode) +
                                " (points or lines) is not drawn; showroomd renders triangles, strips and fans");
      return;
    }
    if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        prim.mode != TINYGLTF_MODE_TRIANGLE_FAN && prim.mode != -1)
      throw invalid_scene(who + ".mode " + std::to_string(prim.mode) + " is not a glTF primitive mode");
    int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    auto attr = [&](const char* name) -> int {
      auto it = prim.attributes.find(name);
      return it == prim.attributes.end() ? -1 : it->second;
    };
    if (attr("POSITION") < 0) throw invalid_scene(who + " has no POSITION attribute");
    Geometry g;
    g.positions = as_vecs<3>(acc_.floats(attr("POSITION"), 3, who + " POSITION"));
    size_t vc = g.positions.size();
    auto same_count = [&](size_t c, const char* name) {
      if (c != vc)
        throw invalid_scene(who + " " + name + " has " + std::to_string(c) + " elements but POSITION has " + std::to_string(vc));
    };
    if (attr("NORMAL") >= 0) g.normals = as_vecs<3>(acc_.floats(attr("NORMAL"), 3, who + " NORMAL")), same_count(g.normals.size(), "NORMAL");
    if (attr("TANGENT") >= 0) g.tangents = as_vecs<4>(acc_.floats(attr("TANGENT"), 4, who + " TANGENT")), same_count(g.tangents.size(), "TANGENT");
    if (attr("TEXCOORD_0") >= 0) g.uv0 = as_vecs<2>(acc_.floats(attr("TEXCOORD_0"), 2, who + " TEXCOORD_0")), same_count(g.uv0.size(), "TEXCOORD_0");
    if (attr("TEXCOORD_1") >= 0) g.uv1 = as_vecs<2>(acc_.floats(attr("TEXCOORD_1"), 2, who + " TEXCOORD_1")), same_count(g.uv1.size(), "TEXCOORD_1");
    if (int c = attr("COLOR_0"); c >= 0) {
      if (acc_.components(c, who + " COLOR_0") == 3) {
        auto rgb = as_vecs<3>(acc_.floats(c, 3, who + " COLOR_0"));
        for (auto& v : rgb) g.colors.push_back(glm::vec4(v, 1.0f));
      } else {
        g.colors = as_vecs<4>(acc_.floats(c, 4, who + " COLOR_0"));
      }
      same_count(g.colors.size(), "COLOR_0");
    }
    check_finite_positions(g.positions, who);

    // Indices.
    std::vector<uint32_t> raw;
    if (prim.indices >= 0) {
      raw = acc_.uints(prim.indices, 1, who + " indices");
      for (size_t i = 0; i < raw.size(); ++i)
        if (raw[i] >= vc)
          throw invalid_scene(who + ": index " + std::to_string(raw[i]) + " at position " + std::to_string(i) + " of " +
                              idx("accessors", prim.indices) + " is out of range; POSITION has " + std::to_string(vc) + " vertices");
    } else {
      raw.resize(vc);
      for (size_t i = 0; i < vc; ++i) raw[i] = uint32_t(i);
    }
    g.indices = triangulate(mode, raw, who, scene_.warnings);
    if (g.indices.empty()) {
      scene_.warnings.push_back(who + " has no complete triangle and was skipped");
      return;
    }
    triangles_ += g.indices.size() / 3;
    if (triangles_ > uint64_t(limits_.max_triangles))
      throw too_large("the scene has more than " + std::to_string(limits_.max_triangles) +
                                " triangles (--max-triangles)");

    morph(g, prim, mesh, node, who);

    // Skin at bind pose: the node's own transform is ignored, as the spec says for skinned meshes.
    std::vector<glm::mat4> joint_matrices;
    if (node.skin >= 0) {
      if (size_t(node.skin) >= m_.skins.size())
        throw invalid_scene(idx("nodes", n) + ".skin names skins[" + std::to_string(node.skin) + "], which does not exist");
      if (attr("JOINTS_0") >= 0 && attr("WEIGHTS_0") >= 0) {
        const auto& skin = m_.skins[node.skin];
        std::string sw = idx("skins", node.skin);
        std::vector<glm::mat4> ibm(skin.joints.size(), glm::mat4(1.0f));
        if (skin.inverseBindMatrices >= 0) {
          auto f = acc_.floats(skin.inverseBindMatrices, 16, sw + " inverseBindMatrices");
          if (f.size() / 16 < skin.joints.size())
            throw invalid_scene(sw + ".inverseBindMatrices has fewer matrices than the skin has joints");
          for (size_t j = 0; j < ibm.size(); ++j) std::memcpy(&ibm[j], &f[j * 16], 64);
        }
        for (size_t j = 0; j < skin.joints.size(); ++j) {
          int jn = skin.joints[j];
          if (jn < 0 || size_t(jn) >= m_.nodes.size())
            throw invalid_scene(sw + ".joints names nodes[" + std::to_string(jn) + "], which does not exist");
          joint_matrices.push_back(walk.world[jn] * ibm[j]);
        }
        auto joints = acc_.uints(attr("JOINTS_0"), 4, who + " JOINTS_0");
        auto weights = acc_.floats(attr("WEIGHTS_0"), 4, who + " WEIGHTS_0");
        same_count(joints.size() / 4, "JOINTS_0");
        same_count(weights.size() / 4, "WEIGHTS_0");
        for (size_t v = 0; v < vc; ++v) {
          glm::uvec4 j(joints[v * 4], joints[v * 4 + 1], joints[v * 4 + 2], joints[v * 4 + 3]);
          for (int k = 0; k < 4; ++k)
            if (j[k] >= joint_matrices.size())
              throw invalid_scene(who + " JOINTS_0 element " + std::to_string(v) + " names joint " + std::to_string(j[k]) +
                                  " but " + sw + " has " + std::to_string(joint_matrices.size()));
          g.joints.push_back(j);
          g.weights.push_back(glm::vec4(weights[v * 4], weights[v * 4 + 1], weights[v * 4 + 2], weights[v * 4 + 3]));
        }
      }
    }

    if (g.normals.empty()) {
      budget_.charge(mul_sat(g.indices.size(), sizeof(Vertex) + 4), who + " (flat shading: " +
                                                                   std::to_string(g.indices.size()) + " vertices)");
      unweld(g);
    }
    repair_normals(g, who, scene_.warnings);
    repair_finite(g.uv0, glm::vec2(0.0f), who + " TEXCOORD_0", scene_.warnings);
    repair_finite(g.uv1, glm::vec2(0.0f), who + " TEXCOORD_1", scene_.warnings);
    repair_finite(g.colors, glm::vec4(1.0f), who + " COLOR_0", scene_.warnings);
    repair_finite(g.tangents, glm::vec4(1, 0, 0, 1), who + " TANGENT", scene_.warnings);

    uint32_t mat = material_index(prim.material);
    auto mappings = variant_mappings(prim, who);
    // Tangents for the normal map of the default material or of any variant's.
    std::vector<uint32_t> uses{mat};
    for (auto& [v, m] : mappings) uses.push_back(m);
    for (uint32_t u : uses) {
      if (!g.tangents.empty() || scene_.materials[u].textures[normal].image < 0) continue;
      const auto& uvs = scene_.materials[u].textures[normal].texcoord == 1 ? g.uv1 : g.uv0;
      if (!uvs.empty()) g.tangents = generate_tangents(g.positions, g.normals, uvs, g.indices);
    }

    // Bake into world space: the scene's vertices and indices, and their GPU staging copies.
    budget_.charge(2 * (mul_sat(g.positions.size(), sizeof(Vertex)) + mul_sat(g.indices.size(), 4)),
                   who + " (" + std::to_string(g.positions.size()) + " vertices)");
    glm::mat4 world = walk.world[n];
    bool skinned = !joint_matrices.empty();
    Draw draw;
    draw.material = mat;
    draw.variant_materials = std::move(mappings);
    draw.node = uint32_t(n);
    draw.first_index = uint32_t(scene_.indices.size());
    draw.index_count = uint32_t(g.indices.size());
    uint32_t base = uint32_t(scene_.vertices.size());
    Bounds b;
    float sign_sum = 0.0f;
    for (size_t v = 0; v < g.positions.size(); ++v) {
      glm::mat4 M = world;
      if (skinned) {
        glm::vec4 w = g.weights[v];
        float ws = w.x + w.y + w.z + w.w;
        if (!(ws > 1e-8f) || !std::isfinite(ws)) M = glm::mat4(1.0f);
        else {
          M = glm::mat4(0.0f);
          for (int k = 0; k < 4; ++k) M += joint_matrices[g.joints[v][k]] * (w[k] / ws);
        }
      }
      glm::mat3 M3(M);
      float det = glm::determinant(M3);
      sign_sum += det < 0 ? -1.0f : 1.0f;
      glm::mat3 N = std::abs(det) > 1e-30f ? glm::transpose(glm::inverse(M3)) : M3;
      Vertex out;
      out.position = glm::vec3(M * glm::vec4(g.positions[v], 1.0f));
      glm::vec3 nn = N * g.normals[v];
      float nl = glm::length(nn);
      out.normal = (nl > 1e-20f && std::isfinite(nl)) ? nn / nl : glm::vec3(0, 1, 0);
      if (!g.tangents.empty()) {
        glm::vec3 t = M3 * glm::vec3(g.tangents[v]);
        float tl = glm::length(t);
        out.tangent = glm::vec4(tl > 1e-20f && std::isfinite(tl) ? t / tl : glm::vec3(1, 0, 0),
                                (g.tangents[v].w < 0 ? -1.0f : 1.0f) * (det < 0 ? -1.0f : 1.0f));
      }
      if (!g.uv0.empty()) out.uv0 = g.uv0[v];
      if (!g.uv1.empty()) out.uv1 = g.uv1[v];
      if (!g.colors.empty()) out.color = glm::clamp(g.colors[v], glm::vec4(0.0f), glm::vec4(1.0f));
      if (!finite(out.position))
        throw invalid_scene(who + ": vertex " + std::to_string(v) + " leaves the float range after applying nodes[" +
                            std::to_string(n) + "]'s transform");
      b.add(out.position);
      scene_.vertices.push_back(out);
    }
    draw.mirrored = sign_sum < 0;
    for (size_t t = 0; t < g.indices.size(); t += 3) {
      // A mirroring transform turns counter-clockwise triangles clockwise; rewind them so every
      // draw uses the same front face.
      uint32_t a = g.indices[t], b1 = g.indices[t + 1], c = g.indices[t + 2];
      if (draw.mirrored) std::swap(b1, c);
      scene_.indices.insert(scene_.indices.end(), {base + a, base + b1, base + c});
    }
    draw.bounds_min = b.min;
    draw.bounds_max = b.max;
    scene_.bounds.add(b.min);
    scene_.bounds.add(b.max);
    scene_.draws.push_back(draw);
  }

  void morph(Geometry& g, const tinygltf::Primitive& prim, const tinygltf::Mesh& mesh, const tinygltf::Node& node,
             const std::string& who) {
    const auto& targets = prim.targets;
    if (targets.empty()) return;
    const std::vector<double>& weights = node.weights.empty() ? mesh.weights : node.weights;
    for (size_t t = 0; t < targets.size() && t < weights.size(); ++t) {
      float w = float(weights[t]);
      if (!std::isfinite(w)) throw invalid_scene(who + ": morph target weight " + std::to_string(t) + " is NaN or Inf");
      if (w == 0.0f) continue;
      auto apply = [&](const char* name, auto& dst, auto tag) {
        auto it = targets[t].find(name);
        if (it == targets[t].end() || dst.empty()) return;
        constexpr int N = decltype(tag)::value;
        auto d = as_vecs<N>(acc_.floats(it->second, N, who + " targets[" + std::to_string(t) + "]." + name));
        if (d.size() != dst.size()) throw invalid_scene(who + " targets[" + std::to_string(t) + "]." + name + " count differs from POSITION");
        for (size_t i = 0; i < d.size(); ++i)
          for (int k = 0; k < N; ++k) dst[i][k] += w * d[i][k];
      };
      apply("POSITION", g.positions, std::integral_constant<int, 3>{});
      apply("NORMAL", g.normals, std::integral_constant<int, 3>{});
      std::vector<glm::vec3> tan3;
      for (auto& tv : g.tangents) tan3.push_back(glm::vec3(tv));
      apply("TANGENT", tan3, std::integral_constant<int, 3>{});
      for (size_t i = 0; i < tan3.size(); ++i) g.tangents[i] = glm::vec4(tan3[i], g.tangents[i].w);
    }
    check_finite_positions(g.positions, who + " (after morph targets)");
  }

 private:
  tinygltf::Model& m_;
  Accessors acc_;
  const RenderLimits& limits_;
  MemoryBudget& budget_;
  Scene scene_;
  int default_material_ = -1;
  uint64_t triangles_ = 0;
};

}  // namespace

namespace {
// The JSON before tinygltf sees it: nesting depth, the memory its parse and buffers take, and
// the types of every property (see gltf_schema.h).
void check_json(std::string_view text, MemoryBudget& budget) {
  if (text.empty()) return;  // a malformed GLB header: tinygltf says what is wrong
  JsonShape shape = scan_json(text);
  // A parsed JSON value costs about 48 bytes in a DOM; ours here and tinygltf's after it.
  budget.charge(2 * (mul_sat(shape.values, 48) + text.size()), "the glTF JSON (" + std::to_string(text.size()) + " bytes)");
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) {
    // Parse again with exceptions for the position of the error.
    try {
      (void)nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw invalid_scene(std::string("the glTF cannot be read: ") + e.what());
    }
  }
  check_gltf_schema(doc);
  // Buffers as declared: tinygltf holds each one whole (a copy of the bundle file, the GLB BIN
  // chunk or a decoded data: uri).
  uint64_t buffers = 0;
  if (auto it = doc.find("buffers"); it != doc.end())
    for (auto& b : *it)
      if (b.contains("byteLength")) buffers = std::min(buffers + b["byteLength"].get<uint64_t>(), uint64_t(1) << 62);
  budget.charge(buffers, "the glTF buffers (" + std::to_string(buffers) + " bytes declared)");
}
}  // namespace

Scene import_gltf(std::string_view bytes, const Bundle& bundle, const RenderLimits& limits, MemoryBudget* budget) {
  if (bytes.empty()) throw invalid_input("the scene body is empty");
  MemoryBudget own(uint64_t(limits.max_request_bytes));
  if (!budget) budget = &own;
  bool binary = bytes.size() >= 4 && bytes.substr(0, 4) == "glTF";
  check_json(binary ? glb_json_chunk(bytes) : bytes, *budget);
  LoadContext ctx{&bundle, &limits, budget, {}, {}};
  tinygltf::TinyGLTF loader;
  tinygltf::FsCallbacks fs{};
  fs.FileExists = &fs_exists;
  fs.ExpandFilePath = &fs_expand;
  fs.ReadWholeFile = &fs_read;
  fs.WriteWholeFile = &fs_write;
  fs.user_data = &ctx;
  loader.SetFsCallbacks(fs);
  loader.SetImageLoader(&load_image, &ctx);
  tinygltf::Model model;
  std::string err, warn;
  bool ok;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, data, unsigned(bytes.size()), "")
                : loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), "");
  } catch (const std::exception& e) {
    ok = false;
    err = e.what();
  }
  if (!ctx.budget_refusal.empty())
    throw RenderError(ErrorKind::too_large, "request-too-large", ctx.budget_refusal);
  if (!ok) {
    std::string detail = !ctx.refusal.empty() ? ctx.refusal : err;
    while (!detail.empty() && (detail.back() == '\n' || detail.back() == ' ')) detail.pop_back();
    if (detail.empty()) detail = "tinygltf could not parse the asset";
    throw invalid_scene((binary ? "the .glb cannot be read: " : "the glTF cannot be read: ") + detail);
  }
  if (model.asset.version.empty() || model.asset.version[0] != '2')
    throw invalid_scene("asset.version is " + quote(model.asset.version) + "; showroomd reads glTF 2.0");
  return Importer(model, limits, *budget).run();
}

Scene import_gltf(const std::vector<uint8_t>& bytes, const Bundle& bundle, const RenderLimits& limits, MemoryBudget* budget) {
  return import_gltf(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), bundle, limits, budget);
}

}  // namespace showroom::scene

namespace showroom::scene {
Scene import_bundle(const Bundle& bundle, const RenderLimits& limits, MemoryBudget* budget) {
  return import_gltf(bundle.files.at(bundle.main_file()), bundle, limits, budget);
}
}  // namespace showroom::scene
