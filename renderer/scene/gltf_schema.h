#pragma once
// The glTF JSON checked before tinygltf reads it. tinygltf skips a value of the wrong type
// without a word (a texture index of -1, pbrMetallicRoughness as an array, a name that is a
// number) and converts `extras` recursively, so a deep enough nesting overflows the stack.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>
#include <string_view>

#include <nlohmann/json.hpp>

namespace showroom::scene {

// Deeper nesting of arrays and objects is refused; glTF itself needs about 8.
constexpr int kMaxJsonDepth = 64;

struct JsonShape {
  int depth = 0;          // deepest nesting of arrays and objects
  uint64_t values = 0;    // numbers, strings, literals, arrays and objects (roughly: separators)
};

// Scans JSON text without parsing it: nesting depth and value count, so that the depth limit and
// the memory estimate of the parse come before any recursion or allocation. Throws a 422 at the
// first byte beyond kMaxJsonDepth.
JsonShape scan_json(std::string_view text);

// The JSON text of a .glb (its first chunk), or empty when the header is malformed (tinygltf
// then reports it).
std::string_view glb_json_chunk(std::string_view glb);
// The bytes of a .glb's BIN chunk as far as the file holds them; nothing when it has none.
std::optional<uint64_t> glb_bin_chunk_size(std::string_view glb);

// Checks the types of every glTF property and known extension property that showroomd reads,
// and that every required extension is one it draws. Throws a 422 whose detail begins with the
// JSON pointer of the value at fault ("/materials/0/pbrMetallicRoughness: expected an object").
void check_gltf_schema(const nlohmann::json& doc);

// What tinygltf trusts and does not check, checked on the JSON (after check_gltf_schema), with the
// JSON pointer of the value at fault:
//  - every bufferView lies inside its buffer (offset, length, stride; overflow-safe), a GLB's
//    buffers without a uri inside its BIN chunk (`glb_bin`): tinygltf hands an image's bytes to the
//    decoder from the view's offset without a bounds check;
//  - an image's bufferView exists;
//  - the nodes form a forest: a node is the child of one parent, once, and no chain of parents
//    is a cycle (a node listed twice as a child made the walk exponential in the depth).
void check_gltf_structure(const nlohmann::json& doc, std::optional<uint64_t> glb_bin);

// The extensions showroomd draws (a glTF may require these).
const std::vector<std::string>& supported_extensions();

}  // namespace showroom::scene
