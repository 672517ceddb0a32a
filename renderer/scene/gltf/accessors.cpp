#include "scene/gltf/accessors.h"

#include <algorithm>
#include <cstring>

#include "core/errors.h"
#include "scene/gltf/common.h"

namespace showroom::scene::gltf {

const tinygltf::Accessor& Accessors::get(int index, const std::string& use) const {
  if (index < 0 || size_t(index) >= m_.accessors.size())
    throw invalid_scene(use + " names accessors[" + std::to_string(index) + "], but the asset has " +
                        std::to_string(m_.accessors.size()) + " accessors");
  const tinygltf::Accessor& a = m_.accessors[index];
  if (a.count == 0) throw invalid_scene(idx("accessors", index) + " (" + use + ") has count 0");
  return a;
}

const tinygltf::Accessor& Accessors::get(int index, const std::string& use, int components, const std::string& who) const {
  const tinygltf::Accessor& a = get(index, use);
  int nc = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  if (nc != components)
    throw invalid_scene(who + " has " + std::to_string(nc) + " components per element; " +
                        std::to_string(components) + " expected");
  return a;
}

// Checks that `count` elements of `elem` bytes, `stride` apart (0: the view's stride or packed),
// from `offset` lie inside bufferView `view_index`, and returns its first byte. Overflow-safe:
// counts come from the file.
const uint8_t* Accessors::view_range(int view_index, uint64_t offset, uint64_t stride, uint64_t count, uint64_t elem,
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

Accessors::Ranges Accessors::ranges(const tinygltf::Accessor& a, const std::string& who) const {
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
std::vector<V> Accessors::allocate(const tinygltf::Accessor& a, int nc, const std::string& who) const {
  uint64_t n = mul_sat(a.count, uint64_t(nc));
  budget_.charge(mul_sat(n, 2 * sizeof(V)), who + " (" + std::to_string(a.count) + " elements)");
  return std::vector<V>(size_t(n), V(0));
}

template <class F>
void Accessors::visit(const tinygltf::Accessor& a, const Ranges& r, F&& f) const {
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

// Reads an accessor as `components` floats per element, converting normalized integers.
std::vector<float> Accessors::floats(int index, int components, const std::string& use) const {
  std::string who = idx("accessors", index) + " (" + use + ")";
  const tinygltf::Accessor& a = get(index, use, components, who);
  int nc = components;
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
std::vector<uint32_t> Accessors::uints(int index, int components, const std::string& use) const {
  std::string who = idx("accessors", index) + " (" + use + ")";
  const tinygltf::Accessor& a = get(index, use, components, who);
  int nc = components;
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

int Accessors::components(int index, const std::string& use) const {
  return tinygltf::GetNumComponentsInType(uint32_t(get(index, use).type));
}

}  // namespace showroom::scene::gltf
