// The structs in shaders/include/shared_structs.h are compiled by both C++ and glslang; this
// checks that glslang's std140/std430 offsets equal the C++ offsets, member by member.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdio>
#include <map>
#include <regex>
#include <string>

#include "shared_structs.h"
#include "vk/spirv_reflect.h"

using namespace showroom::gpu;

namespace {
std::map<std::string, long> reflect() {
  std::string cmd = std::string(GLSLANG) + " -q --target-env vulkan1.3 -I" + SHADER_INCLUDE_DIR + " -o /dev/null " + LAYOUT_PROBE + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::map<std::string, long> out;
  if (!p) return out;
  char line[1024];
  std::regex re(R"(^([A-Za-z_][A-Za-z0-9_\.\[\]]*): offset (-?\d+))");
  while (fgets(line, sizeof line, p)) {
    std::cmatch m;
    if (std::regex_search(line, m, re)) out[m[1].str()] = std::stol(m[2].str());
  }
  pclose(p);
  return out;
}
}  // namespace

#define CHECK_MEMBER(prefix, type, member) \
  ASSERT_TRUE(r.count(prefix #member)) << prefix #member " missing from reflection"; \
  EXPECT_EQ(r[prefix #member], long(offsetof(type, member))) << #type "::" #member;

TEST(SharedLayout, FrameUniforms) {
  auto r = reflect();
  ASSERT_FALSE(r.empty()) << "glslang reflection failed";
  CHECK_MEMBER("frame.", FrameUniforms, view);
  CHECK_MEMBER("frame.", FrameUniforms, proj);
  CHECK_MEMBER("frame.", FrameUniforms, view_proj);
  CHECK_MEMBER("frame.", FrameUniforms, ray_origin);
  CHECK_MEMBER("frame.", FrameUniforms, ray_dir);
  CHECK_MEMBER("frame.", FrameUniforms, depth_params);
  CHECK_MEMBER("frame.", FrameUniforms, camera_pos);
  CHECK_MEMBER("frame.", FrameUniforms, viewport);
  CHECK_MEMBER("frame.", FrameUniforms, ambient_sky);
  CHECK_MEMBER("frame.", FrameUniforms, ambient_ground);
  CHECK_MEMBER("frame.", FrameUniforms, background_top);
  CHECK_MEMBER("frame.", FrameUniforms, background_bottom);
  CHECK_MEMBER("frame.", FrameUniforms, tonemap);
  CHECK_MEMBER("frame.", FrameUniforms, counts);
  CHECK_MEMBER("frame.", FrameUniforms, stage);
  CHECK_MEMBER("frame.", FrameUniforms, env);
  CHECK_MEMBER("frame.", FrameUniforms, shading);
  CHECK_MEMBER("frame.", FrameUniforms, inputs);
  CHECK_MEMBER("frame.", FrameUniforms, stage_surface);
  CHECK_MEMBER("frame.", FrameUniforms, bloom);
  CHECK_MEMBER("frame.", FrameUniforms, backdrop);
  CHECK_MEMBER("frame.", FrameUniforms, mirror_plane);
  CHECK_MEMBER("frame.", FrameUniforms, mirror_surface);
  CHECK_MEMBER("frame.", FrameUniforms, transmittance);
  CHECK_MEMBER("frame.", FrameUniforms, attenuation);
  CHECK_MEMBER("frame.", FrameUniforms, env_sh);
  // A struct member is listed by its members.
  ASSERT_TRUE(r.count("frame.probes.count"));
  EXPECT_EQ(r["frame.probes.count"], long(offsetof(FrameUniforms, probes)));
  EXPECT_EQ(r["frame.probes.centre"], long(offsetof(FrameUniforms, probes) + offsetof(ReflectionProbes, centre)));
}

TEST(SharedLayout, EnvironmentLight) {
  auto r = reflect();
  CHECK_MEMBER("env_light.", EnvironmentLight, sh);
  CHECK_MEMBER("env_light.", EnvironmentLight, sky);
  CHECK_MEMBER("env_light.", EnvironmentLight, ground);
  CHECK_MEMBER("env_light.", EnvironmentLight, maps);
}

TEST(SharedLayout, LightData) {
  auto r = reflect();
  CHECK_MEMBER("lights.", LightData, position_range);
  CHECK_MEMBER("lights.", LightData, direction_type);
  CHECK_MEMBER("lights.", LightData, color_intensity);
  CHECK_MEMBER("lights.", LightData, spot);
  CHECK_MEMBER("lights.", LightData, shadow_disk);
}

TEST(SharedLayout, GlowSprite) {
  auto r = reflect();
  CHECK_MEMBER("glow.", GlowSprite, position_size);
  CHECK_MEMBER("glow.", GlowSprite, radiance_radius);
  CHECK_MEMBER("glow.", GlowSprite, taps);
}

TEST(SharedLayout, MaterialUniforms) {
  auto r = reflect();
  CHECK_MEMBER("material.", MaterialUniforms, base_color_factor);
  CHECK_MEMBER("material.", MaterialUniforms, emissive);
  CHECK_MEMBER("material.", MaterialUniforms, params);
  CHECK_MEMBER("material.", MaterialUniforms, params2);
  CHECK_MEMBER("material.", MaterialUniforms, uv_set_a);
  CHECK_MEMBER("material.", MaterialUniforms, uv_set_b);
  CHECK_MEMBER("material.", MaterialUniforms, uv_set_c);
  CHECK_MEMBER("material.", MaterialUniforms, coat);
  CHECK_MEMBER("material.", MaterialUniforms, flakes);
  CHECK_MEMBER("material.", MaterialUniforms, flake_color);
  CHECK_MEMBER("material.", MaterialUniforms, flip_color);
  CHECK_MEMBER("material.", MaterialUniforms, transmission);
  CHECK_MEMBER("material.", MaterialUniforms, attenuation);
  CHECK_MEMBER("material.", MaterialUniforms, uv_set_d);
  CHECK_MEMBER("material.", MaterialUniforms, sheen);
  CHECK_MEMBER("material.", MaterialUniforms, subsurface);
  CHECK_MEMBER("material.", MaterialUniforms, uv_xform);
}

TEST(SharedLayout, SubsurfaceProfiles) {
  auto r = reflect();
  CHECK_MEMBER("sss.", SubsurfaceProfiles, count);
  // glslang lists an array of structs by its first element's members (the stride is 96: the
  // static_assert on sizeof(SubsurfaceProfile) holds the C++ side to it).
  const long first = long(offsetof(SubsurfaceProfiles, profile));
  for (auto [name, offset] : {std::pair<const char*, long>{"blends", offsetof(SubsurfaceProfile, blends)},
                              {"exponents", offsetof(SubsurfaceProfile, exponents)},
                              {"original", offsetof(SubsurfaceProfile, original)}}) {
    const std::string key = std::string("sss.profile.") + name;
    ASSERT_TRUE(r.count(key)) << key << " missing from reflection";
    EXPECT_EQ(r[key], first + offset) << key;
  }
}

// A pass's declared inputs and its shader's bindings are one truth: the SPIR-V is read back.
TEST(SharedLayout, ShaderBindingsAreReadFromTheSpirv) {
  using showroom::vk::check_bindings;
  using showroom::vk::reflect_bindings;
  auto lighting = reflect_bindings("lighting.frag");
  std::map<uint32_t, std::string> samplers;
  int storage = 0;
  for (auto& b : lighting) {
    if (b.set == 1 && b.type == VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER) samplers[b.binding] = b.name;
    if (b.set == 0 && b.type == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER) ++storage;  // frame constants, lights
  }
  // The lighting binds its inputs by these names (renderer/passes/lighting.cpp's table).
  std::map<uint32_t, std::string> expected{{0, "gbuffer_depth"},    {1, "gbuffer_albedo"},  {2, "gbuffer_normal"},
                                           {3, "gbuffer_material"}, {4, "gbuffer_emission"}, {5, "gbuffer_coat"},
                                           {6, "gbuffer_sheen"},    {7, "environment_dfg"}, {8, "ao"},
                                           {9, "shadow"},           {10, "shadow_thickness"}, {11, "ambient_diffuse"},
                                           {12, "ambient_specular"}, {13, "ambient_added"}, {14, "shadow_1"},
                                           {15, "shadow_2"},         {16, "shadow_3"},       {17, "ambient_cube"},
                                           {18, "probe_cube0"},      {19, "probe_cube1"},    {20, "probe_cube2"},
                                           {21, "probe_cube3"}};
  EXPECT_EQ(samplers, expected);
  EXPECT_EQ(storage, 2);
  EXPECT_NO_THROW(check_bindings("tonemap.frag", 1, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}));
  EXPECT_THROW(check_bindings("tonemap.frag", 1, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}),
               std::logic_error);
  EXPECT_THROW(check_bindings("lighting.frag", 1, {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}), std::logic_error);
  EXPECT_THROW(check_bindings("tonemap.frag", 1, {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE}), std::logic_error);
}

TEST(SharedLayout, ReflectionProbes) {
  auto r = reflect();
  CHECK_MEMBER("probes.", ReflectionProbes, count);
  CHECK_MEMBER("probes.", ReflectionProbes, box_min);
  CHECK_MEMBER("probes.", ReflectionProbes, box_max);
  CHECK_MEMBER("probes.", ReflectionProbes, centre);
}

TEST(SharedLayout, ShadowLights) {
  auto r = reflect();
  // glslang lists an array of structs once, by its first element's members.
  CHECK_MEMBER("shadow_lights.light.", ShadowLight, light);
  CHECK_MEMBER("shadow_lights.light.", ShadowLight, params);
  CHECK_MEMBER("shadow_lights.light.", ShadowLight, to_light);
  CHECK_MEMBER("shadow_lights.light.", ShadowLight, soft);
  // vec4 and mat4 members only: no padding, so the array's std430 stride is the C++ size.
  EXPECT_EQ(sizeof(ShadowLight), offsetof(ShadowLight, soft) + sizeof(glm::vec4));
  EXPECT_EQ(sizeof(ShadowLights), SR_MAX_SHADOWED_LIGHTS * sizeof(ShadowLight));
}

TEST(SharedLayout, IrradianceGrid) {
  auto r = reflect();
  CHECK_MEMBER("grid.", IrradianceGrid, origin);
  CHECK_MEMBER("grid.", IrradianceGrid, spacing);
  CHECK_MEMBER("grid.", IrradianceGrid, counts);
}
