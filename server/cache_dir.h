#pragma once
// showroomd's --cache-dir (issue 40): what a later start of the daemon reuses. The Vulkan
// pipeline cache (pipelines.bin: vk/context.h checks a file's device and driver and ignores a
// foreign or broken one) and Mesa's compiled shaders (mesa/, as MESA_SHADER_CACHE_DIR, unless the
// environment names one: lavapipe compiles each shader on the frame that first uses it, two
// seconds of a cold start on this project's 2-core machines).
#include <string>

namespace showroom::server {

struct CacheDir {
  std::string dir;             // empty: no cache (--cache-dir none, or none could be made)
  std::string pipeline_cache;  // dir/pipelines.bin
  std::string shader_cache;    // dir/mesa
  std::string problem;         // why there is none, when one was wanted
};

// `wanted`: the flag's value; empty: $XDG_CACHE_HOME/showroom, else $HOME/.cache/showroom; "none":
// none. Makes the folders; a folder that cannot be made is no cache, never a failed start.
CacheDir make_cache_dir(const std::string& wanted);

}  // namespace showroom::server
