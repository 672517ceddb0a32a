#include "scene/gltf/geometry.h"

#include <tiny_gltf.h>

#include "core/errors.h"

namespace showroom::scene::gltf {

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

void flatten_into(Scene& scene, Draw draw, const Geometry& g, const glm::mat4& world,
                  const std::vector<glm::mat4>& joint_matrices, const std::string& who, int node) {
  bool skinned = !joint_matrices.empty();
  draw.first_index = uint32_t(scene.indices.size());
  draw.index_count = uint32_t(g.indices.size());
  uint32_t base = uint32_t(scene.vertices.size());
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
                          std::to_string(node) + "]'s transform");
    b.add(out.position);
    scene.vertices.push_back(out);
  }
  draw.mirrored = sign_sum < 0;
  for (size_t t = 0; t < g.indices.size(); t += 3) {
    // A mirroring transform turns counter-clockwise triangles clockwise; rewind them so every
    // draw uses the same front face.
    uint32_t a = g.indices[t], b1 = g.indices[t + 1], c = g.indices[t + 2];
    if (draw.mirrored) std::swap(b1, c);
    scene.indices.insert(scene.indices.end(), {base + a, base + b1, base + c});
  }
  draw.bounds_min = b.min;
  draw.bounds_max = b.max;
  scene.bounds.add(b.min);
  scene.bounds.add(b.max);
  scene.draws.push_back(draw);
}

}  // namespace showroom::scene::gltf
