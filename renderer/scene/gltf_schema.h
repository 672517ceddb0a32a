#pragma once
// The glTF JSON checked before tinygltf reads it. tinygltf skips a value of the wrong type
// without a word (a texture index of -1, pbrMetallicRoughness as an array, a name that is a
// number) and converts `extras` recursively, so a deep enough nesting overflows the stack.
#include <cstdint>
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

// Checks the types of every glTF property and known extension property that showroomd reads,
// and that every required extension is one it draws. Throws a 422 whose detail begins with the
// JSON pointer of the value at fault ("/materials/0/pbrMetallicRoughness: expected an object").
void check_gltf_schema(const nlohmann::json& doc);

// The extensions showroomd draws (a glTF may require these).
const std::vector<std::string>& supported_extensions();

}  // namespace showroom::scene
