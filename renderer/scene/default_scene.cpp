#include "scene/default_scene.h"

#include <cmath>

namespace showroom::scene {

namespace {
void add_draw(Scene& s, uint32_t base, uint32_t first, uint32_t material, uint32_t node) {
  Draw d;
  d.first_index = first;
  d.index_count = uint32_t(s.indices.size()) - first;
  d.material = material;
  d.node = node;
  Bounds b;
  for (size_t i = base; i < s.vertices.size(); ++i) b.add(s.vertices[i].position);
  d.bounds_min = b.min;
  d.bounds_max = b.max;
  s.bounds.add(b.min);
  s.bounds.add(b.max);
  s.draws.push_back(d);
}

void add_sphere(Scene& s, glm::vec3 c, float r, uint32_t material, const std::string& name) {
  const int rings = 32, segments = 64;
  uint32_t base = uint32_t(s.vertices.size()), first = uint32_t(s.indices.size());
  for (int i = 0; i <= rings; ++i) {
    float v = float(i) / rings, theta = v * 3.14159265f;
    for (int j = 0; j <= segments; ++j) {
      float u = float(j) / segments, phi = u * 6.2831853f;
      glm::vec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi));
      Vertex vx;
      vx.position = c + n * r;
      vx.normal = n;
      vx.tangent = glm::vec4(-std::sin(phi), 0.0f, -std::cos(phi), 1.0f);
      vx.uv0 = {u, v};
      s.vertices.push_back(vx);
    }
  }
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      uint32_t a = base + i * (segments + 1) + j, b = a + segments + 1;
      s.indices.insert(s.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  s.node_names.push_back(name);
  add_draw(s, base, first, material, uint32_t(s.node_names.size() - 1));
}

Material make(const char* name, glm::vec4 color, float metallic, float roughness) {
  Material m;
  m.name = name;
  m.base_color = color;
  m.metallic = metallic;
  m.roughness = roughness;
  return m;
}
}  // namespace

Scene default_scene() {
  Scene s;
  s.materials.push_back(make("floor", {0.28f, 0.28f, 0.3f, 1.0f}, 0.0f, 0.5f));
  s.materials.push_back(make("gold", {1.0f, 0.77f, 0.34f, 1.0f}, 1.0f, 0.22f));
  s.materials.push_back(make("red paint", {0.62f, 0.03f, 0.03f, 1.0f}, 0.0f, 0.12f));
  s.materials.push_back(make("rough copper", {0.95f, 0.64f, 0.54f, 1.0f}, 1.0f, 0.55f));
  s.materials.push_back(make("white plastic", {0.85f, 0.85f, 0.85f, 1.0f}, 0.0f, 0.45f));
  Material glass = make("glass", {0.9f, 0.95f, 1.0f, 0.2f}, 0.0f, 0.04f);
  glass.alpha_mode = AlphaMode::blend;
  s.materials.push_back(glass);
  Material glow = make("glow", {0.05f, 0.05f, 0.05f, 1.0f}, 0.0f, 0.5f);
  glow.emissive = {6.0f, 3.2f, 1.0f};
  s.materials.push_back(glow);
  // KHR_materials_variants, as a configurator would use them: repaint, or swap metals for chrome.
  s.materials.push_back(make("blue paint", {0.02f, 0.1f, 0.55f, 1.0f}, 0.0f, 0.12f));  // 7
  s.materials.push_back(make("chrome", {0.95f, 0.95f, 0.97f, 1.0f}, 1.0f, 0.05f));     // 8
  s.variants = {"blue paint", "chrome"};

  // No floor of its own (issue 39): it stands on the stage, which fades into the studio sweep.
  // Material 0 stays, unused, so that the others keep their indices.
  add_sphere(s, {-2.2f, 0.5f, 0.0f}, 0.5f, 1, "gold sphere");
  add_sphere(s, {-1.1f, 0.5f, 0.0f}, 0.5f, 2, "red paint sphere");
  add_sphere(s, {0.0f, 0.5f, 0.0f}, 0.5f, 3, "rough copper sphere");
  add_sphere(s, {1.1f, 0.5f, 0.0f}, 0.5f, 4, "white plastic sphere");
  add_sphere(s, {2.2f, 0.5f, 0.0f}, 0.5f, 5, "glass sphere");
  add_sphere(s, {0.55f, 0.18f, 0.9f}, 0.18f, 6, "glow sphere");
  s.draws[1].variant_materials = {{1, 8}};  // gold -> chrome
  s.draws[2].variant_materials = {{0, 7}};  // red paint -> blue paint
  s.draws[3].variant_materials = {{1, 8}};  // rough copper -> chrome
  // Frame the spheres rather than the whole floor.
  s.bounds = Bounds{};
  s.bounds.add({-2.8f, 0.0f, -0.6f});
  s.bounds.add({2.8f, 1.1f, 1.1f});
  return s;
}

}  // namespace showroom::scene
