# glTF import with validation, bundles and the default scene: no GPU. Shared by the renderer,
# the fuzz targets and the tests.
add_library(showroom_scene STATIC bundle.cpp gltf_import.cpp
  gltf/files.cpp gltf/accessors.cpp gltf/nodes.cpp gltf/materials.cpp gltf/subsurface.cpp gltf/geometry.cpp
  gltf_schema.cpp tangents.cpp default_scene.cpp)
target_include_directories(showroom_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(showroom_scene
  PUBLIC showroom_core glm::glm
  PRIVATE TinyGLTF::TinyGLTF PkgConfig::PNG PkgConfig::TURBOJPEG PkgConfig::LIBZIP)
