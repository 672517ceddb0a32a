#include "cache_dir.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace showroom::server {

CacheDir make_cache_dir(const std::string& wanted) {
  CacheDir c;
  if (wanted == "none") return c;
  std::string dir = wanted;
  if (dir.empty()) {
    const char* xdg = std::getenv("XDG_CACHE_HOME");
    const char* home = std::getenv("HOME");
    if (xdg && *xdg) dir = std::string(xdg) + "/showroom";
    else if (home && *home) dir = std::string(home) + "/.cache/showroom";
    else return c;
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(dir) / "mesa", ec);
  if (ec) {
    c.problem = "--cache-dir " + dir + " cannot be made (" + ec.message() + "): every start compiles its shaders again";
    return c;
  }
  c.dir = dir;
  c.pipeline_cache = (std::filesystem::path(dir) / "pipelines.bin").string();
  c.shader_cache = (std::filesystem::path(dir) / "mesa").string();
  return c;
}

}  // namespace showroom::server
