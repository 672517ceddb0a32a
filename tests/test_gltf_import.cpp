// Validation of glTF input before anything reaches the GPU: each failure is a 4xx naming the
// object at fault, each safe repair is reported.
#include <gtest/gtest.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

#include "gltf_builder.h"
#include "problem.h"
#include "render_params.h"
#include "scene/gltf_import.h"

using namespace showroom;
using namespace showroom::test;

namespace {
scene::Scene load(const std::string& json, protocol::Limits limits = {}) {
  return scene::import_gltf(bytes(json), scene::Bundle{}, limits);
}
void expect_problem(const std::string& json, int status, const std::string& needle, protocol::Limits limits = {}) {
  try {
    load(json, limits);
    FAIL() << "accepted; expected " << status << " mentioning '" << needle << "'";
  } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
    EXPECT_EQ(p.status, status) << p.what();
    EXPECT_NE(std::string(p.what()).find(needle), std::string::npos) << "detail: " << p.what();
  }
}
}  // namespace

TEST(GltfImport, LoadsQuadAsGltfAndGlb) {
  auto b = quad_scene();
  auto s = load(b.gltf());
  EXPECT_EQ(s.triangle_count(), 2u);
  EXPECT_EQ(s.draws.size(), 1u);
  EXPECT_TRUE(s.warnings.empty());
  EXPECT_NEAR(s.bounds.max.x, 1.0f, 1e-6);
  auto g = scene::import_gltf(b.glb(), scene::Bundle{}, {});
  EXPECT_EQ(g.triangle_count(), 2u);
}

TEST(GltfImport, NodeTransformsAreBakedInWorldSpace) {
  auto b = quad_scene();
  b.j["nodes"][0]["translation"] = {0, 0, -5};
  b.j["nodes"][0]["scale"] = {2, 2, 2};
  auto s = load(b.gltf());
  EXPECT_NEAR(s.vertices[0].position.z, -5.0f, 1e-5);
  EXPECT_NEAR(s.vertices[1].position.x, 2.0f, 1e-5);
  EXPECT_NEAR(s.vertices[0].normal.z, 1.0f, 1e-5);
}

TEST(GltfImport, MirroredTransformRewindsTriangles) {
  auto b = quad_scene();
  b.j["nodes"][0]["scale"] = {-1, 1, 1};
  auto s = load(b.gltf());
  ASSERT_TRUE(s.draws[0].mirrored);
  // After rewinding, the triangle's geometric normal (CCW) agrees with the vertex normal.
  auto& v = s.vertices;
  auto& i = s.indices;
  glm::vec3 n = glm::cross(v[i[1]].position - v[i[0]].position, v[i[2]].position - v[i[0]].position);
  EXPECT_GT(glm::dot(n, v[i[0]].normal), 0.0f);
}

TEST(GltfImport, IndexOutOfRange) {
  GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  int i = b.indices({0, 1, 7});
  b.mesh(p, -1, i);
  b.scene({b.node({{"mesh", 0}})});
  expect_problem(b.gltf(), 422, "index 7 at position 2");
}

TEST(GltfImport, NodeCycle) {
  auto b = quad_scene();
  b.node({{"children", {2}}});
  b.node({{"children", {1}}});
  b.j["nodes"][0]["children"] = {1};
  expect_problem(b.gltf(), 422, "cycle");
}

TEST(GltfImport, NodeCycleOutsideTheScene) {
  auto b = quad_scene();
  b.node({{"children", {2}}});
  b.node({{"children", {1}}});
  expect_problem(b.gltf(), 422, "cycle");
}

TEST(GltfImport, SelfChild) {
  auto b = quad_scene();
  b.j["nodes"][0]["children"] = {0};
  expect_problem(b.gltf(), 422, "nodes[0]");
}

TEST(GltfImport, NodeWithTwoParents) {
  auto b = quad_scene();
  int c = b.node({{"mesh", 0}});
  b.j["nodes"][0]["children"] = {c};
  int other = b.node({{"children", {c}}});
  b.j["scenes"][0]["nodes"].push_back(other);
  expect_problem(b.gltf(), 422, "two parents");
}

TEST(GltfImport, ChildIndexOutOfRange) {
  auto b = quad_scene();
  b.j["nodes"][0]["children"] = {42};
  expect_problem(b.gltf(), 422, "nodes[42]");
}

TEST(GltfImport, AccessorPastTheEndOfItsBufferView) {
  auto b = quad_scene();
  b.j["accessors"][0]["count"] = 400;
  expect_problem(b.gltf(), 422, "accessors[0]");
}

TEST(GltfImport, BufferViewPastTheEndOfItsBuffer) {
  auto b = quad_scene();
  b.j["bufferViews"][0]["byteLength"] = 100000;
  std::string json = b.gltf();
  try {
    load(json);
    FAIL() << "accepted";
  } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
    EXPECT_EQ(p.status, 422);
  }
}

// An image's bufferView past its buffer: tinygltf handed the decoder a pointer past the buffer
// (offset 2^32 crashed the daemon; smaller ones read past the buffer). Refused at the view's
// pointer before tinygltf reads a byte, in a .glb and in a .gltf.
TEST(GltfImport, ImageBufferViewPastItsBufferIsRefusedFirst) {
  for (uint64_t offset : {uint64_t(4294967296), uint64_t(100000), uint64_t(3273)}) {
    auto b = quad_scene();
    std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', 13, 10, 26, 10, 0, 0, 0, 13};
    int a = b.accessor(png.data(), png.size(), 5121, "SCALAR", png.size());
    int view = b.j["accessors"][a]["bufferView"];
    b.j["accessors"].erase(size_t(a));
    b.j["bufferViews"][view]["byteOffset"] = offset;
    b.j["images"] = {{{"bufferView", view}, {"mimeType", "image/png"}}};
    b.j["textures"] = {{{"source", 0}}};
    b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
    b.j["meshes"][0]["primitives"][0]["material"] = 0;
    std::string pointer = "/bufferViews/" + std::to_string(view) + ": spans bytes " + std::to_string(offset);
    auto glb = b.glb();
    try {
      scene::import_gltf(glb, scene::Bundle{}, {});
      ADD_FAILURE() << "offset " << offset << " accepted";
    } catch (const RenderError& err) {
      EXPECT_EQ(protocol::to_problem(err).status, 422);
      EXPECT_NE(std::string(err.what()).find(pointer), std::string::npos) << err.what();
    }
    expect_problem(b.gltf(), 422, pointer);
  }
}

TEST(GltfImport, BufferViewsAreCheckedAgainstTheirBuffers) {
  auto stride = quad_scene();
  stride.j["bufferViews"][0]["byteStride"] = 2;
  expect_problem(stride.gltf(), 422, "/bufferViews/0/byteStride");
  auto buffer = quad_scene();
  buffer.j["bufferViews"][1]["buffer"] = 3;
  expect_problem(buffer.gltf(), 422, "/bufferViews/1/buffer");
  // The GLB's buffer may not claim more than its BIN chunk holds.
  auto lie = quad_scene();
  try {
    scene::import_gltf(lie.glb(lie.bin.size() + 1000), scene::Bundle{}, {});
    ADD_FAILURE() << "accepted";
  } catch (const RenderError& err) {
    EXPECT_NE(std::string(err.what()).find("/buffers/0/byteLength"), std::string::npos) << err.what();
  }
}

// A GLB cut short inside its BIN chunk (the chunk says 120 bytes, 113 are there): tinygltf copied
// the buffer from past the end of the input (found in 14 s by the structure-aware mutator on the
// code before the structure check). The buffer is checked against what the file holds.
TEST(GltfImport, GlbCutShortInItsBinChunkIsRefused) {
  auto glb = quad_scene().glb();
  glb.resize(glb.size() - 7);
  uint32_t total = uint32_t(glb.size());
  std::memcpy(glb.data() + 8, &total, 4);
  try {
    scene::import_gltf(glb, scene::Bundle{}, {});
    ADD_FAILURE() << "accepted";
  } catch (const RenderError& err) {
    EXPECT_EQ(protocol::to_problem(err).status, 422) << err.what();
    EXPECT_NE(std::string(err.what()).find("/buffers/0/byteLength"), std::string::npos) << err.what();
  }
}

// A valid chain of 100,000 nodes (each the only child of the one before): the cycle check walked
// every node's whole parent chain, 5e9 steps on the render thread. Each chain is walked once now.
TEST(GltfImport, ALongNodeChainIsCheckedInLinearTime) {
  auto b = quad_scene();
  int first = int(b.j["nodes"].size());
  const int n = 100000;
  for (int k = 0; k < n; ++k) b.node(k + 1 < n ? nlohmann::json{{"children", {first + k + 1}}} : nlohmann::json{{"mesh", 0}});
  b.j["scenes"][0]["nodes"].push_back(first);
  auto s = load(b.gltf());
  EXPECT_EQ(s.draws.size(), 2u);
}

// tinygltf reads every buffer of a GLB that has no uri from the BIN chunk, not only the first.
TEST(GltfImport, EveryGlbBufferWithoutAUriFitsTheBinChunk) {
  auto b = quad_scene();
  nlohmann::json out = b.j;
  out["buffers"] = {{{"byteLength", b.bin.size()}}, {{"byteLength", b.bin.size() + 100}}};
  out["bufferViews"][0]["buffer"] = 1;
  try {
    scene::import_gltf(b.glb_of(out), scene::Bundle{}, {});
    ADD_FAILURE() << "accepted";
  } catch (const RenderError& err) {
    EXPECT_NE(std::string(err.what()).find("/buffers/1/byteLength"), std::string::npos) << err.what();
  }
}

// Every node listing the same child twice, 40 levels deep: 2^40 paths, which wedged the render
// thread and grew its memory without bound. A duplicate child is refused at its pointer, at once.
TEST(GltfImport, DuplicateChildIsRefusedAtItsPointer) {
  auto b = quad_scene();
  int first = int(b.j["nodes"].size());
  for (int k = 0; k < 40; ++k) b.node({{"children", {first + k + 1, first + k + 1}}});
  b.node({{"mesh", 0}});
  b.j["scenes"][0]["nodes"].push_back(first);
  expect_problem(b.gltf(), 422, "/nodes/" + std::to_string(first) + "/children/1: lists nodes[" + std::to_string(first + 1) + "] a second time");
}

TEST(GltfImport, AccessorNamesMissingBufferView) {
  auto b = quad_scene();
  b.j["accessors"][0]["bufferView"] = 99;
  expect_problem(b.gltf(), 422, "");
}

TEST(GltfImport, NaNPositionIsRefused) {
  GltfBuilder b;
  float nan = std::numeric_limits<float>::quiet_NaN();
  int p = b.floats({0, 0, 0, 1, 0, 0, nan, 1, 0}, "VEC3", 3);
  b.j["accessors"][p].erase("min");
  b.j["accessors"][p].erase("max");
  b.mesh(p, -1, -1);
  b.scene({b.node({{"mesh", 0}})});
  expect_problem(b.gltf(), 422, "NaN or Inf");
}

TEST(GltfImport, InfPositionIsRefused) {
  GltfBuilder b;
  float inf = std::numeric_limits<float>::infinity();
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, inf, 0}, "VEC3", 3);
  b.j["accessors"][p].erase("min");
  b.j["accessors"][p].erase("max");
  b.mesh(p, -1, -1);
  b.scene({b.node({{"mesh", 0}})});
  expect_problem(b.gltf(), 422, "POSITION element 2");
}

TEST(GltfImport, TransformOverflowIsRefused) {
  auto b = quad_scene();
  b.j["nodes"][0]["scale"] = {1e38, 1e38, 1e38};
  b.j["nodes"][0]["translation"] = {3e38, 0, 0};
  expect_problem(b.gltf(), 422, "float range");
}

TEST(GltfImport, ZeroLengthNormalsAreRepairedAndReported) {
  GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  float nan = std::numeric_limits<float>::quiet_NaN();
  int n = b.floats({0, 0, 0, 0, 0, 1, nan, 0, 0}, "VEC3", 3);
  b.mesh(p, n, -1);
  b.scene({b.node({{"mesh", 0}})});
  auto s = load(b.gltf());
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("2 zero-length or non-finite normals"), std::string::npos) << s.warnings[0];
  for (auto& v : s.vertices) {
    EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5);
    EXPECT_NEAR(v.normal.z, 1.0f, 1e-5);  // the face normal of a CCW triangle in XY
  }
}

TEST(GltfImport, MissingNormalsGiveFlatShading) {
  GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC3", 3);
  int i = b.indices({0, 1, 2, 0, 3, 1});
  b.mesh(p, -1, i);
  b.scene({b.node({{"mesh", 0}})});
  auto s = load(b.gltf());
  EXPECT_EQ(s.vertices.size(), 6u);  // unwelded
  EXPECT_TRUE(s.warnings.empty());
  EXPECT_NEAR(s.vertices[0].normal.z, 1.0f, 1e-5);
  EXPECT_NEAR(s.vertices[3].normal.y, 1.0f, 1e-5);  // (0,0,0) (0,0,1) (1,0,0) winds towards +Y
}

TEST(GltfImport, StripsAndFansAreTriangulated) {
  for (int mode : {5, 6}) {
    GltfBuilder b;
    int p = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 2, 1, 0}, "VEC3", 3);
    b.mesh(p, -1, -1, -1, mode);
    b.scene({b.node({{"mesh", 0}})});
    auto s = load(b.gltf());
    EXPECT_EQ(s.triangle_count(), 3u) << "mode " << mode;
  }
}

TEST(GltfImport, LinesAreSkippedWithAWarning) {
  auto b = quad_scene();
  int p = b.floats({0, 0, 0, 1, 1, 1}, "VEC3", 3);
  b.j["meshes"][0]["primitives"].push_back({{"attributes", {{"POSITION", p}}}, {"mode", 1}});
  auto s = load(b.gltf());
  EXPECT_EQ(s.triangle_count(), 2u);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("points or lines"), std::string::npos);
}

TEST(GltfImport, OnlyLinesIsAnError) {
  GltfBuilder b;
  int p = b.floats({0, 0, 0, 1, 1, 1}, "VEC3", 3);
  b.mesh(p, -1, -1, -1, 1);
  b.scene({b.node({{"mesh", 0}})});
  expect_problem(b.gltf(), 422, "draws nothing");
}

TEST(GltfImport, TriangleLimit) {
  protocol::Limits l;
  l.max_triangles = 1;
  expect_problem(quad_scene().gltf(), 413, "max-triangles", l);
}

TEST(GltfImport, MaterialIndexOutOfRange) {
  auto b = quad_scene();
  b.j["meshes"][0]["primitives"][0]["material"] = 3;
  expect_problem(b.gltf(), 422, "materials[3]");
}

TEST(GltfImport, TextureIndexOutOfRange) {
  auto b = quad_scene();
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 5}}}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  expect_problem(b.gltf(), 422, "textures[5]");
}

// JSON has no NaN; an out-of-range number is the nearest a .gltf gets, and must be a 422.
TEST(GltfImport, OverflowingMaterialFactorIsRefused) {
  auto b = quad_scene();
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"roughnessFactor", 1.0}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  std::string json = b.gltf();
  auto at = json.find("\"roughnessFactor\":1.0");
  ASSERT_NE(at, std::string::npos);
  json.replace(at, 21, "\"roughnessFactor\":1e999");  // parses as Inf
  expect_problem(json, 422, "cannot be read");
}

TEST(GltfImport, UndecodableImage) {
  auto b = quad_scene();
  b.j["images"] = {{{"uri", "data:image/png;base64," + base64({0x89, 'P', 'N', 'G', 1, 2, 3, 4, 5, 6, 7, 8, 9})}}};
  expect_problem(b.gltf(), 422, "images[0]");
}

TEST(GltfImport, NonImageData) {
  auto b = quad_scene();
  b.j["images"] = {{{"uri", "data:image/png;base64," + base64({'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'})}}};
  expect_problem(b.gltf(), 422, "not a PNG or JPEG");
}

TEST(GltfImport, RefusesFileSystemUris) {
  for (std::string uri : {"/etc/passwd", "../secret.bin", "file:///etc/passwd", "a/../../b.bin", "http://example.com/x.bin"}) {
    auto b = quad_scene();
    nlohmann::json j = nlohmann::json::parse(b.gltf());
    j["buffers"][0]["uri"] = uri;
    try {
      load(j.dump());
      FAIL() << uri << " was accepted";
    } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
      EXPECT_EQ(p.status, 422) << uri;
    }
  }
}

TEST(GltfImport, ResolvesUrisInsideTheBundle) {
  auto b = quad_scene();
  nlohmann::json j = b.j;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "data/quad%20buffer.bin"}}};
  scene::Bundle bundle;
  bundle.add("scene.gltf", bytes(j.dump()));
  bundle.add("data/quad buffer.bin", b.bin);
  auto s = scene::import_bundle(bundle, {});
  EXPECT_EQ(s.triangle_count(), 2u);
  scene::Bundle missing;
  missing.add("scene.gltf", bytes(j.dump()));
  EXPECT_THROW(scene::import_bundle(missing, {}), RenderError);
}

TEST(GltfImport, MalformedJsonIsA4xx) {
  try {
    load("{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [");
    FAIL();
  } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
    EXPECT_GE(p.status, 400);
    EXPECT_LT(p.status, 500);
  }
  try {
    scene::import_gltf({'g', 'l', 'T', 'F', 2, 0, 0, 0, 99, 0, 0, 0}, scene::Bundle{}, {});
    FAIL();
  } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
    EXPECT_EQ(p.status, 422);
  }
}

TEST(GltfImport, CamerasAndLights) {
  auto b = quad_scene();
  b.j["cameras"] = {{{"type", "orthographic"}, {"orthographic", {{"xmag", 2}, {"ymag", 2}, {"znear", 0.1}, {"zfar", 10}}}},
                    {{"type", "perspective"}, {"perspective", {{"yfov", 0.7}, {"znear", 0.1}}}}};
  b.j["extensionsUsed"] = {"KHR_lights_punctual"};
  b.j["extensions"] = {{"KHR_lights_punctual", {{"lights", {{{"type", "point"}, {"intensity", 10}, {"color", {1, 0.5, 0.25}}}}}}}};
  int cam = b.node({{"camera", 0}, {"translation", {0, 0, 5}}});
  int light = b.node({{"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}, {"translation", {1, 2, 3}}});
  b.j["scenes"][0]["nodes"].push_back(cam);
  b.j["scenes"][0]["nodes"].push_back(light);
  auto s = load(b.gltf());
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_TRUE(s.cameras[0].placed);
  EXPECT_TRUE(s.cameras[0].orthographic);
  EXPECT_FALSE(s.cameras[1].placed);
  EXPECT_NEAR(s.cameras[0].world[3].z, 5.0f, 1e-6);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].type, scene::LightType::point);
  EXPECT_NEAR(s.lights[0].position.y, 2.0f, 1e-6);

  b.j["cameras"][1]["perspective"]["znear"] = 0;
  expect_problem(b.gltf(), 422, "cameras[1]");
}

TEST(GltfImport, EmissiveStrengthAndTextureTransform) {
  auto b = quad_scene();
  b.j["materials"] = {{{"emissiveFactor", {1, 0.5, 0}},
                       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4}}}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  auto s = load(b.gltf());
  EXPECT_NEAR(s.materials[0].emissive.x, 4.0f, 1e-6);
  EXPECT_NEAR(s.materials[0].emissive.y, 2.0f, 1e-6);
}

TEST(GltfImport, MorphTargetAtDefaultWeight) {
  auto b = quad_scene();
  int d = b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  b.j["meshes"][0]["primitives"][0]["targets"] = {{{"POSITION", d}}};
  b.j["meshes"][0]["weights"] = {0.5};
  auto s = load(b.gltf());
  EXPECT_NEAR(s.vertices[0].position.z, 0.5f, 1e-6);
}

TEST(GltfImport, SkinAtBindPose) {
  auto b = quad_scene();
  std::vector<uint8_t> joints(16, 0);
  int j = b.accessor(joints.data(), joints.size(), 5121, "VEC4", 4);
  int w = b.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4", 4);
  b.j["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"] = j;
  b.j["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] = w;
  int joint = b.node({{"translation", {0, 0, -3}}});
  b.j["skins"] = {{{"joints", {joint}}}};  // no inverseBindMatrices: identity
  b.j["nodes"][0]["skin"] = 0;
  b.j["nodes"][0]["translation"] = {100, 0, 0};  // ignored for skinned meshes
  b.j["scenes"][0]["nodes"].push_back(joint);
  auto s = load(b.gltf());
  EXPECT_NEAR(s.vertices[0].position.z, -3.0f, 1e-6);
  EXPECT_NEAR(s.vertices[0].position.x, -1.0f, 1e-6);

  b.j["skins"][0]["joints"] = {77};
  expect_problem(b.gltf(), 422, "skins[0]");
}

// tinygltf converts `extras` recursively: 30,000 nested arrays overflowed the stack (SIGSEGV).
// Any nesting beyond the limit is a 422 before tinygltf sees it.
TEST(GltfImport, DeepNestingIsRefusedBeforeParsing) {
  auto b = quad_scene();
  std::string json = b.gltf();
  std::string deep = std::string(30000, '[') + std::string(30000, ']');
  std::string in_extras = json.substr(0, json.size() - 1) + ",\"extras\":" + deep + "}";
  expect_problem(in_extras, 422, "deep");
  std::string unknown_key = json.substr(0, json.size() - 1) + ",\"whatever\":" + std::string(100000, '[') + std::string(100000, ']') + "}";
  expect_problem(unknown_key, 422, "deep");
  // Brackets inside strings are not nesting.
  std::string in_string = json.substr(0, json.size() - 1) + ",\"extras\":\"" + std::string(1000, '[') + "\"}";
  EXPECT_NO_THROW(load(in_string));
  // Within the limit it still loads.
  std::string fine = json.substr(0, json.size() - 1) + ",\"extras\":" + std::string(40, '[') + std::string(40, ']') + "}";
  EXPECT_NO_THROW(load(fine));
}

// The accessor's bounds are checked before its output is allocated: with 1 MiB of budget, a
// count of 4e8 over a 36-byte bufferView is a 422 (bounds), not a 413 (the allocation) or 16 s
// and 4.9 GB. Counts near 2^62 and 2^64 are 422s too, not length_error 500s.
TEST(GltfImport, AccessorCountsAreCheckedBeforeAllocating) {
  for (double count : {4e8, 4611686018427387904.0, 18446744073709549568.0}) {
    auto b = quad_scene();
    b.j["accessors"][0]["count"] = uint64_t(count);
    MemoryBudget budget(1 << 20);
    try {
      scene::import_gltf(b.glb(), scene::Bundle{}, {}, &budget);
      ADD_FAILURE() << "accepted count " << count;
    } catch (const RenderError& err) {
    auto p = protocol::to_problem(err);
      EXPECT_EQ(p.status, 422) << p.what();
      std::string d = p.what();  // the schema refuses counts beyond 2^53, the accessor reader the others
      EXPECT_TRUE(d.find("accessors[0]") != std::string::npos || d.find("/accessors/0/count") != std::string::npos) << d;
    }
  }
}

// A buffer-less accessor (all zeros) costs nothing in the file; its count is charged to the
// request's memory budget before the zeros are made.
TEST(GltfImport, BufferlessAccessorsAreChargedToTheBudget) {
  auto b = quad_scene();
  b.j["accessors"][0].erase("bufferView");
  b.j["accessors"][0]["count"] = 12000000;  // 4 million triangles of zeros
  b.j["meshes"][0]["primitives"][0].erase("indices");
  b.j["meshes"][0]["primitives"][0]["attributes"].erase("NORMAL");
  protocol::Limits limits;
  limits.max_request_bytes = 256 << 20;
  expect_problem(b.gltf(), 413, "accessors[0]", limits);
}

// glTF type errors are 422s with a JSON pointer; tinygltf alone skips them and renders.
TEST(GltfImport, SchemaTypeErrorsNameTheJsonPointer) {
  struct Case {
    const char* what;
    std::function<void(nlohmann::json&)> edit;
    const char* pointer;
  };
  std::vector<Case> cases = {
      {"scene name", [](auto& j) { j["scenes"][0]["name"] = 5; }, "/scenes/0/name: expected a string"},
      {"texture index -1",
       [](auto& j) {
         j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", -1}}}}}}};
       },
       "/materials/0/pbrMetallicRoughness/baseColorTexture/index: expected a non-negative integer"},
      {"pbr as array", [](auto& j) { j["materials"] = {{{"pbrMetallicRoughness", nlohmann::json::array()}}}; },
       "/materials/0/pbrMetallicRoughness: expected an object"},
      {"non-object extension", [](auto& j) { j["nodes"][0]["extensions"] = {{"KHR_lights_punctual", 3}}; },
       "/nodes/0/extensions/KHR_lights_punctual: expected an object"},
      {"string for a number", [](auto& j) { j["materials"] = {{{"alphaCutoff", "0.5"}}}; },
       "/materials/0/alphaCutoff: expected a finite number"},
      {"matrix length", [](auto& j) { j["nodes"][0]["matrix"] = {1, 0, 0}; }, "/nodes/0/matrix: expected an array of 16 numbers"},
      {"attribute", [](auto& j) { j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = "0"; },
       "/meshes/0/primitives/0/attributes/POSITION: expected a non-negative integer"},
      {"extension field", [](auto& j) { j["materials"] = {{{"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", true}}}}}}}; },
       "/materials/0/extensions/KHR_materials_emissive_strength/emissiveStrength: expected a finite number"},
  };
  for (auto& c : cases) {
    auto b = quad_scene();
    c.edit(b.j);
    SCOPED_TRACE(c.what);
    expect_problem(b.gltf(), 422, c.pointer);
  }
  expect_problem("[]", 422, "/: expected an object");
}

// A required extension that cannot be drawn is a 422 (today it rendered without it); required
// extensions that are drawn load.
TEST(GltfImport, RequiredExtensionsMustBeDrawable) {
  auto b = quad_scene();
  b.j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  b.j["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  expect_problem(b.gltf(), 422, "/extensionsRequired/0");
  expect_problem(b.gltf(), 422, "KHR_draco_mesh_compression");
  b.j["extensionsUsed"] = {"KHR_texture_transform"};
  b.j["extensionsRequired"] = {"KHR_texture_transform"};
  EXPECT_NO_THROW(load(b.gltf()));
  // Used but not required: drawn without it.
  b.j["extensionsUsed"] = {"KHR_draco_mesh_compression"};
  b.j.erase("extensionsRequired");
  EXPECT_NO_THROW(load(b.gltf()));
}

// A texture is charged (decoded bytes, copies, mips) when its header is read, before decoding.
TEST(GltfImport, DecodedTexturesAreChargedToTheBudget) {
  std::vector<unsigned char> png;
  {
    OIIO::ImageSpec spec(2048, 2048, 3, OIIO::TypeDesc::UINT8);
    std::vector<uint8_t> px(size_t(2048) * 2048 * 3, 128);
    OIIO::Filesystem::IOVecOutput out(png);
    auto o = OIIO::ImageOutput::create("t.png");
    ASSERT_TRUE(o && o->set_ioproxy(&out) && o->open("t.png", spec));
    ASSERT_TRUE(o->write_image(OIIO::TypeDesc::UINT8, px.data()));
    o->close();
  }
  auto b = quad_scene();
  b.j["images"] = {{{"uri", "data:image/png;base64," + base64(std::vector<uint8_t>(png.begin(), png.end()))}}};
  b.j["textures"] = {{{"source", 0}}};
  b.j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  protocol::Limits limits;
  limits.max_request_bytes = 32 << 20;  // 2048x2048 needs about 60 MiB
  expect_problem(b.gltf(), 413, "images[0]", limits);
  EXPECT_NO_THROW(load(b.gltf()));  // the default budget takes it
}

// glTF images carry straight alpha: a texel of alpha 128 keeps its colour (OpenImageIO would
// premultiply it on read unless told not to), and one of alpha 0 keeps its colour too.
TEST(GltfImport, TextureAlphaStaysStraight) {
  const uint8_t texels[8] = {200, 100, 50, 128, 10, 20, 30, 0};
  std::vector<unsigned char> png;
  {
    OIIO::ImageSpec spec(2, 1, 4, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1);  // write the values as given
    OIIO::Filesystem::IOVecOutput out(png);
    auto o = OIIO::ImageOutput::create("t.png");
    ASSERT_TRUE(o && o->set_ioproxy(&out) && o->open("t.png", spec));
    ASSERT_TRUE(o->write_image(OIIO::TypeDesc::UINT8, texels));
    o->close();
  }
  auto b = quad_scene();
  b.j["images"] = {{{"uri", "data:image/png;base64," + base64(std::vector<uint8_t>(png.begin(), png.end()))}}};
  b.j["textures"] = {{{"source", 0}}};
  b.j["materials"] = {{{"alphaMode", "BLEND"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
  b.j["meshes"][0]["primitives"][0]["material"] = 0;
  scene::Scene s = load(b.gltf());
  ASSERT_EQ(s.images.size(), 1u);
  ASSERT_EQ(s.images[0].rgba8.size(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(int(s.images[0].rgba8[i]), int(texels[i])) << "byte " << i;
}
