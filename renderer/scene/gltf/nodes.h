#pragma once
// Stage 3, the node forest: child indices in range, one parent each, no cycle; world matrices.
#include <vector>

#include <glm/glm.hpp>

namespace tinygltf {
class Model;
}

namespace showroom::scene::gltf {

struct NodeWalk {
  std::vector<glm::mat4> world;  // per node
  std::vector<int> order;        // visited nodes of the default scene, parents before children
};

NodeWalk walk_nodes(const tinygltf::Model& m);

}  // namespace showroom::scene::gltf
