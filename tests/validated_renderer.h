#pragma once
// One Renderer per test process on the default device (lavapipe here), with the validation
// layer on: tests check validation_messages() stays 0.
#include <memory>

#include "renderer.h"

namespace showroom::test {

inline Renderer& renderer() {
  static std::unique_ptr<Renderer> r = [] {
    vk::ContextOptions o;
    o.validation = true;
    return std::make_unique<Renderer>(o);
  }();
  return *r;
}

}  // namespace showroom::test
