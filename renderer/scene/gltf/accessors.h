#pragma once
// Stage 2, accessors: every read is bounds-checked against its bufferView and buffer before the
// output exists, overflow-safe (counts come from the file), and charged to the budget.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <tiny_gltf.h>

#include "core/memory_budget.h"

namespace showroom::scene::gltf {

class Accessors {
 public:
  Accessors(const tinygltf::Model& m, MemoryBudget& budget) : m_(m), budget_(budget) {}

  // Reads an accessor as `components` floats per element, converting normalized integers.
  std::vector<float> floats(int index, int components, const std::string& use) const;
  // Reads an integer accessor (indices, joints) as uint32 per component.
  std::vector<uint32_t> uints(int index, int components, const std::string& use) const;
  int components(int index, const std::string& use) const;

 private:
  // Where an accessor's elements and sparse substitutions are, all checked.
  struct Ranges {
    const uint8_t* base = nullptr;  // null: no bufferView, all zeros before sparse
    uint64_t stride = 0;
    const uint8_t* sparse_indices = nullptr;
    const uint8_t* sparse_values = nullptr;
    int index_size = 0;
  };

  const tinygltf::Accessor& get(int index, const std::string& use) const;
  // The same, with `components` per element required.
  const tinygltf::Accessor& get(int index, const std::string& use, int components, const std::string& who) const;
  const uint8_t* view_range(int view_index, uint64_t offset, uint64_t stride, uint64_t count, uint64_t elem,
                            const std::string& who, uint64_t* out_stride) const;
  Ranges ranges(const tinygltf::Accessor& a, const std::string& who) const;
  template <class V>
  std::vector<V> allocate(const tinygltf::Accessor& a, int nc, const std::string& who) const;
  template <class F>
  void visit(const tinygltf::Accessor& a, const Ranges& r, F&& f) const;

  const tinygltf::Model& m_;
  MemoryBudget& budget_;
};

template <int N>
std::vector<glm::vec<N, float>> as_vecs(const std::vector<float>& f) {
  std::vector<glm::vec<N, float>> out(f.size() / N);
  std::memcpy(out.data(), f.data(), out.size() * sizeof(out[0]));
  return out;
}

}  // namespace showroom::scene::gltf
