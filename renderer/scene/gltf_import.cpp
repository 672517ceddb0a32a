#include "scene/gltf_import.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <glm/gtc/type_ptr.hpp>

#include "core/errors.h"
#include "core/memory_budget.h"
#include "scene/gltf/accessors.h"
#include "scene/gltf/common.h"
#include "scene/gltf/files.h"
#include "scene/gltf/geometry.h"
#include "scene/gltf/materials.h"
#include "scene/gltf/nodes.h"
#include "scene/gltf_schema.h"
#include "scene/tangents.h"

// The import runs in stages, one file each under gltf/: files and images, accessors, the node
// forest, materials, geometry. This file holds the order and what ties them (cameras, lights,
// skins, morph targets).
namespace showroom::scene {

using namespace gltf;

namespace {

class Importer {
 public:
  Importer(tinygltf::Model& m, const RenderLimits& limits, MemoryBudget& budget)
      : m_(m), acc_(m, budget), limits_(limits), budget_(budget) {}

  Scene run() {
    // What the asset uses and showroomd does not draw (a required one was refused already).
    for (const auto& e : m_.extensionsUsed) {
      const auto& ok = supported_extensions();
      if (std::find(ok.begin(), ok.end(), e) == ok.end())
        scene_.warnings.push_back("extensionsUsed lists " + quote(e) + ", which showroomd does not draw; it is ignored");
    }
    NodeWalk walk = walk_nodes(m_);
    for (size_t i = 0; i < m_.materials.size(); ++i) scene_.materials.push_back(convert_material(m_, i, scene_.warnings));
    subsurface_profiles();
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
    scene_.variants = read_variants(m_);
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
      glow(node, n, walk.world[n]);
      probe(node, n, walk.world[n]);
      if (node.mesh >= 0) mesh(node, n, walk);
      reflector(node, n);
    }
    if (scene_.draws.empty()) throw invalid_scene("the scene draws nothing: no node of the default scene has a triangle mesh");
    return std::move(scene_);
  }

 private:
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

  // extras.showroom of a light (scene.h): each key optional, each checked.
  static void showroom_light_extras(const tinygltf::Value& extras, const std::string& who, Light& out) {
    if (!extras.IsObject() || !extras.Has("showroom")) return;
    const tinygltf::Value& v = extras.Get("showroom");
    if (!v.IsObject()) throw invalid_scene(who + " must be an object");
    if (v.Has("castShadows")) {
      if (!v.Get("castShadows").IsBool()) throw invalid_scene(who + ".castShadows must be true or false");
      out.cast_shadows = v.Get("castShadows").Get<bool>();
    }
    auto number = [&](const char* key, double lo, double hi) {
      const tinygltf::Value& x = v.Get(key);
      double d = x.IsNumber() ? x.GetNumberAsDouble() : std::nan("");
      if (!(d >= lo && d <= hi)) throw invalid_scene(who + "." + key + " must be a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return float(d);
    };
    if (v.Has("angularDiameterDeg")) out.angular_diameter = number("angularDiameterDeg", 0.0, 90.0) * 0.017453293f;
    if (v.Has("radius")) out.radius = number("radius", 0.0, 1e9);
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
    out.cast_shadows = out.type != LightType::point;
    showroom_light_extras(l.extras, "KHR_lights_punctual light " + std::to_string(li) + ".extras.showroom", out);
    out.position = glm::vec3(world[3]);
    glm::vec3 d = glm::mat3(world) * glm::vec3(0, 0, -1);
    float len = glm::length(d);
    out.direction = len > 1e-12f ? d / len : glm::vec3(0, 0, -1);
    scene_.lights.push_back(out);
  }

  // SHOWROOM_glow (docs/glow.schema.json): strict, like our other extension; the schema checked
  // the types, this the keys and ranges. Sizes are scaled by the node's largest axis scale.
  void glow(const tinygltf::Node& node, int n, const glm::mat4& world) {
    auto it = node.extensions.find("SHOWROOM_glow");
    if (it == node.extensions.end()) return;
    std::string who = idx("nodes", n) + ".extensions.SHOWROOM_glow";
    const tinygltf::Value& v = it->second;
    if (!v.IsObject()) throw invalid_scene(who + " must be an object");
    for (const auto& key : v.Keys())
      if (key != "color" && key != "intensity" && key != "size" && key != "radius" && key != "extensions" && key != "extras")
        throw invalid_scene(who + " has no property " + quote(key) + "; it has color, intensity, size, radius");
    auto number = [&](const char* key, double fallback) {
      return v.Has(key) && v.Get(key).IsNumber() ? v.Get(key).GetNumberAsDouble() : fallback;
    };
    glm::vec3 color(1.0f);
    if (v.Has("color") && v.Get("color").IsArray() && v.Get("color").ArrayLen() == 3)
      for (int i = 0; i < 3; ++i) color[i] = float(v.Get("color").Get(i).GetNumberAsDouble());
    double intensity = number("intensity", 1.0), size = number("size", 0.1);
    double radius = number("radius", size * 0.25);
    if (!finite(color) || glm::any(glm::lessThan(color, glm::vec3(0.0f))) || glm::any(glm::greaterThan(color, glm::vec3(1.0f))))
      throw invalid_scene(who + ".color must be three numbers in 0..1");
    if (!(intensity >= 0.0 && intensity <= 1e9)) throw invalid_scene(who + ".intensity must be from 0 to 1e9");
    if (!(size > 0.0 && size <= 1e9)) throw invalid_scene(who + ".size must be above 0 and at most 1e9 (world units)");
    if (!(radius > 0.0 && radius <= size)) throw invalid_scene(who + ".radius must be above 0 and at most size");
    float scale = std::max({glm::length(glm::vec3(world[0])), glm::length(glm::vec3(world[1])), glm::length(glm::vec3(world[2]))});
    Glow g;
    g.position = glm::vec3(world[3]);
    g.radiance = color * float(intensity);
    g.size = float(size) * scale;
    g.radius = float(radius) * scale;
    g.node = uint32_t(n);
    if (!finite(g.position) || !(g.size > 0.0f) || !std::isfinite(g.size) || !(g.radius > 0.0f))
      throw invalid_scene(who + ": the node's transform makes the glow degenerate (zero, NaN or Inf size or position)");
    // A glow is part of what the scene shows: a camera that frames the scene frames its centre
    // (not its size: a flare wider than its height would drop the stage, which lies at the
    // bounds' lowest y, under the geometry).
    scene_.bounds.add(g.position);
    scene_.glows.push_back(g);
  }

  // SHOWROOM_reflection_probe (docs/reflection_probe.schema.json): `extents`, the box's half
  // sizes (each above 0: a box of zero extent has no inside to reflect), and `center`, its
  // centre, both in the node's space; the probe's box is the world bound of the transformed box.
  void probe(const tinygltf::Node& node, int n, const glm::mat4& world) {
    auto it = node.extensions.find("SHOWROOM_reflection_probe");
    if (it == node.extensions.end()) return;
    std::string who = idx("nodes", n) + ".extensions.SHOWROOM_reflection_probe";
    const tinygltf::Value& v = it->second;
    if (!v.IsObject()) throw invalid_scene(who + " must be an object");
    for (const auto& key : v.Keys())
      if (key != "extents" && key != "center" && key != "extensions" && key != "extras")
        throw invalid_scene(who + " has no property " + quote(key) + "; it has extents, center");
    auto vec3_of = [&](const char* key, glm::vec3 fallback, bool required) {
      if (!v.Has(key)) {
        if (required) throw invalid_scene(who + "." + key + " is required: three numbers");
        return fallback;
      }
      const tinygltf::Value& a = v.Get(key);
      if (!a.IsArray() || a.ArrayLen() != 3) throw invalid_scene(who + "." + key + " must be three numbers");
      glm::vec3 out;
      for (int i = 0; i < 3; ++i) {
        if (!a.Get(i).IsNumber()) throw invalid_scene(who + "." + key + " must be three numbers");
        out[i] = float(a.Get(i).GetNumberAsDouble());
      }
      return out;
    };
    glm::vec3 extents = vec3_of("extents", glm::vec3(0.0f), true), centre = vec3_of("center", glm::vec3(0.0f), false);
    if (!finite(centre) || glm::any(glm::greaterThan(glm::abs(centre), glm::vec3(1e9f))))
      throw invalid_scene(who + ".center must be three finite numbers of at most 1e9 in size");
    if (!(extents.x > 0.0f && extents.y > 0.0f && extents.z > 0.0f) || glm::any(glm::greaterThan(extents, glm::vec3(1e9f))))
      throw invalid_scene(who + ".extents must be three numbers above 0 and at most 1e9: the box's half sizes (a box of zero extent reflects nothing)");
    if (scene_.probes.size() >= kMaxReflectionProbes)
      throw invalid_scene(who + ": a scene may have at most " + std::to_string(kMaxReflectionProbes) + " reflection probes");
    ReflectionProbe p;
    p.node = uint32_t(n);
    p.min = glm::vec3(std::numeric_limits<float>::max());
    p.max = -p.min;
    for (int i = 0; i < 8; ++i) {
      glm::vec3 c = centre + glm::vec3(i & 1 ? extents.x : -extents.x, i & 2 ? extents.y : -extents.y, i & 4 ? extents.z : -extents.z);
      glm::vec3 w = glm::vec3(world * glm::vec4(c, 1.0f));
      p.min = glm::min(p.min, w);
      p.max = glm::max(p.max, w);
    }
    // In world space too: each extent at least 1e-6 and a millionth of the largest (the capture's
    // near plane is 1e-4 of it), every coordinate within 1e15 (so its centre and its size are finite).
    glm::vec3 size = p.max - p.min;
    float largest = std::max({size.x, size.y, size.z});
    auto bounded = [](glm::vec3 v) { return finite(v) && glm::all(glm::lessThanEqual(glm::abs(v), glm::vec3(1e15f))); };
    if (!bounded(p.min) || !bounded(p.max) || !(glm::all(glm::greaterThanEqual(size, glm::vec3(std::max(1e-6f, 1e-6f * largest))))))
      throw invalid_scene(who + ": the node's transform makes the probe's box degenerate (an extent under 1e-6 or a "
                                "millionth of the largest, or a coordinate past 1e15, NaN or Inf)");
    scene_.probes.push_back(p);
  }

  // SHOWROOM_planar_reflector (docs/planar_reflector.schema.json): the node's mesh mirrors the
  // scene (the floor_reflection effect). It must be planar in any orientation (every vertex
  // within 1e-4 of the mesh's size, and at least 1e-6, of the plane through its centroid whose
  // normal is the sum of its triangles' area vectors, each turned to agree with the sum so far),
  // and all reflectors of a scene must lie in one plane: the effect mirrors in one.
  void reflector(const tinygltf::Node& node, int n) {
    auto it = node.extensions.find("SHOWROOM_planar_reflector");
    if (it == node.extensions.end()) return;
    std::string who = idx("nodes", n) + ".extensions.SHOWROOM_planar_reflector";
    const tinygltf::Value& v = it->second;
    if (!v.IsObject()) throw invalid_scene(who + " must be an object");
    for (const auto& key : v.Keys())
      if (key != "extensions" && key != "extras") throw invalid_scene(who + " has no property " + quote(key) + "; it has none");
    if (node.mesh < 0) throw invalid_scene(who + ": the node has no mesh to reflect in");
    // In double: a mesh far from the origin keeps its flatness.
    glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max()), centroid(0.0), area(0.0);
    size_t count = 0;
    std::vector<glm::dvec3> points;
    for (Draw& d : scene_.draws) {
      if (d.node != uint32_t(n)) continue;
      for (uint32_t k = d.first_index; k + 3 <= d.first_index + d.index_count; k += 3) {  // triangle lists (the import's)
        glm::dvec3 a(scene_.vertices[scene_.indices[k]].position), b(scene_.vertices[scene_.indices[k + 1]].position),
            c(scene_.vertices[scene_.indices[k + 2]].position);
        // Sign-free: a double-sided mesh exported as two windings must not cancel itself out.
        glm::dvec3 t = glm::cross(b - a, c - a);
        if (glm::dot(t, area) < 0.0) t = -t;
        area += t;
        for (const glm::dvec3& p : {a, b, c}) points.push_back(p), centroid += p, lo = glm::min(lo, p), hi = glm::max(hi, p);
        count += 3;
      }
      d.reflector = true;
    }
    if (count == 0) throw invalid_scene(who + ": the node's mesh has no triangle to reflect in");
    centroid /= double(count);
    const double size = glm::length(hi - lo), tolerance = std::max(1e-6, 1e-4 * size);
    const double a = glm::length(area);
    if (!(a > 1e-12 * std::max(1.0, size * size)) || !std::isfinite(a))
      throw invalid_scene(who + ": the mesh has no area to reflect in (its triangles are degenerate or cancel out)");
    const glm::dvec3 normal = area / a;
    double off = 0.0;
    for (const glm::dvec3& p : points) off = std::max(off, std::abs(glm::dot(normal, p - centroid)));
    if (!(off <= tolerance))
      throw invalid_scene(who + ": the mesh must be planar (a vertex lies " + std::to_string(off) + " off its plane, more than " +
                          std::to_string(tolerance) + ")");
    if (scene_.reflector_plane) {
      const glm::dvec3 other(*scene_.reflector_plane);
      double most = 0.0;
      for (const glm::dvec3& p : points) most = std::max(most, std::abs(glm::dot(other, p) - double(scene_.reflector_plane->w)));
      if (!(most <= tolerance))
        throw invalid_scene(who + ": every planar reflector of a scene must lie in one plane (a vertex of this one lies " +
                            std::to_string(most) + " off another's)");
      return;
    }
    scene_.reflector_plane = glm::vec4(glm::vec3(normal), float(glm::dot(normal, centroid)));
  }

  // The scene's distinct subsurface profiles, each once (the G-buffer holds a pixel's id); a
  // material's id is 1 + its profile's index.
  void subsurface_profiles() {
    for (size_t i = 0; i < scene_.materials.size(); ++i) {
      Material& mat = scene_.materials[i];
      if (!mat.subsurface) continue;
      auto& list = scene_.subsurface_profiles;
      auto it = std::find(list.begin(), list.end(), *mat.subsurface);
      if (it == list.end()) {
        if (list.size() >= kMaxSubsurfaceProfiles)
          throw invalid_scene(idx("materials", i) + ": a scene has at most " + std::to_string(kMaxSubsurfaceProfiles) +
                              " distinct subsurface profiles (SHOWROOM_materials_subsurface with KHR_materials_diffuse_transmission "
                              "and KHR_materials_volume); this is one more");
        list.push_back(*mat.subsurface);
        it = list.end() - 1;
      }
      mat.subsurface_id = uint32_t(it - list.begin()) + 1;
    }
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
          for (size_t j = 0; j < ibm.size(); ++j) std::memcpy(glm::value_ptr(ibm[j]), &f[j * 16], 64);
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
    auto mappings = variant_mappings(m_, prim, scene_.variants.size(), who);
    // Tangents for the normal map of the default material or of any variant's.
    std::vector<uint32_t> uses{mat};
    for (auto& [v, m] : mappings) uses.push_back(m);
    for (uint32_t u : uses)
      for (TextureSlot slot : {normal, clearcoat_normal}) {  // the base's normal map, or the clear coat's
        if (!g.tangents.empty() || scene_.materials[u].textures[slot].image < 0) continue;
        const auto& uvs = scene_.materials[u].textures[slot].texcoord == 1 ? g.uv1 : g.uv0;
        if (!uvs.empty()) g.tangents = generate_tangents(g.positions, g.normals, uvs, g.indices);
      }

    // Bake into world space: the scene's vertices and indices, and their GPU staging copies.
    budget_.charge(2 * (mul_sat(g.positions.size(), sizeof(Vertex)) + mul_sat(g.indices.size(), 4)),
                   who + " (" + std::to_string(g.positions.size()) + " vertices)");
    Draw draw;
    draw.material = mat;
    draw.variant_materials = std::move(mappings);
    draw.node = uint32_t(n);
    flatten_into(scene_, std::move(draw), g, walk.world[n], joint_matrices, who, n);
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
void check_json(std::string_view text, std::optional<uint64_t> glb_bin, MemoryBudget& budget) {
  if (text.empty()) return;  // a malformed GLB header: tinygltf says what is wrong
  JsonShape shape = scan_json(text);
  // A parsed JSON value costs about 48 bytes in a DOM; ours here and tinygltf's after it.
  budget.charge(2 * (mul_sat(shape.values, 48) + text.size()), "the glTF JSON (" + std::to_string(text.size()) + " bytes)");
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded()) {
    // Parse again with exceptions for the position of the error.
    try {
      nlohmann::json again = nlohmann::json::parse(text);
      (void)again;
    } catch (const nlohmann::json::exception& e) {
      throw invalid_scene(std::string("the glTF cannot be read: ") + e.what());
    }
  }
  check_gltf_schema(doc);
  check_gltf_structure(doc, glb_bin);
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
  check_json(binary ? glb_json_chunk(bytes) : bytes, binary ? glb_bin_chunk_size(bytes) : std::nullopt, *budget);
  LoadContext ctx{&bundle, &limits, budget, {}, {}};
  tinygltf::TinyGLTF loader;
  install_callbacks(loader, ctx);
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
