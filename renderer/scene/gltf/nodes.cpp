#include "scene/gltf/nodes.h"

#include <tiny_gltf.h>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include "core/errors.h"
#include "scene/gltf/common.h"

namespace showroom::scene::gltf {

namespace {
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
}  // namespace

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
      if (parent[c] >= 0 && second_parent.empty())
        second_parent = size_t(parent[c]) == i ? idx("nodes", i) + ".children lists nodes[" + std::to_string(c) + "] twice"
                                               : idx("nodes", c) + " has two parents, nodes[" + std::to_string(parent[c]) +
                                                     "] and nodes[" + std::to_string(i) + "]; glTF nodes form a forest";
      parent[c] = int(i);
    }
  }
  // A cycle, reached from a root or not: a parent chain that comes back to itself. Each node's
  // chain is walked once (a chain of a million nodes was a million squared steps).
  std::vector<uint8_t> state(n, 0);  // 0 not seen, 1 on the chain being walked, 2 reaches a root
  std::vector<size_t> chain;
  for (size_t i = 0; i < n; ++i) {
    chain.clear();
    for (size_t at = i; state[at] != 2;) {
      if (state[at] == 1) throw invalid_scene(idx("nodes", at) + " is part of a node cycle");
      state[at] = 1;
      chain.push_back(at);
      if (parent[at] < 0) break;
      at = size_t(parent[at]);
    }
    for (size_t c : chain) state[c] = 2;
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
  // The checks above make this a forest: a plain depth-first walk visits each node once. Bounded
  // all the same: a node reached twice is refused, so the walk is never longer than the node count.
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
        if (seen[*it]) throw invalid_scene(idx("nodes", *it) + " is reached twice in the node forest");
        seen[*it] = true;
        w.world[*it] = w.world[node] * local_matrix(m.nodes[*it], *it);
        stack.push_back(*it);
      }
    }
  }
  return w;
}

}  // namespace showroom::scene::gltf
