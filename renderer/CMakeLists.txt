add_subdirectory(scene)
add_subdirectory(reference)

# The DFG table, integrated once at build time rather than at every Renderer's start.
add_executable(make-dfg-table environment/make_dfg_table.cpp environment/dfg.cpp)
target_include_directories(make-dfg-table PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(make-dfg-table PRIVATE showroom_core glm::glm)
set(DFG_TABLE_CPP ${CMAKE_CURRENT_BINARY_DIR}/dfg_table_data.cpp)
add_custom_command(OUTPUT ${DFG_TABLE_CPP} COMMAND make-dfg-table ${DFG_TABLE_CPP} DEPENDS make-dfg-table
                   COMMENT "integrating the DFG table" VERBATIM)

# One file per effect, and registry.cpp: an effect adds its file and its registry line only.
file(GLOB EFFECT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/effects/*.cpp)

# The Vulkan layer and the frame graph on their own: the sanitizer build's tests link only these.
add_library(showroom_vk STATIC vk/context.cpp vk/resources.cpp vk/pipeline.cpp vk/spirv_reflect.cpp)
target_include_directories(showroom_vk PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/shaders/include)
target_link_libraries(showroom_vk PUBLIC showroom_scene showroom_shaders Vulkan::Vulkan glm::glm)
add_library(showroom_frame_graph STATIC frame_graph.cpp graph_pool.cpp)
target_link_libraries(showroom_frame_graph PUBLIC showroom_vk)

add_library(showroom_renderer STATIC
  camera.cpp
  device_resources.cpp
  gpu_scene.cpp
  passes/common.cpp
  passes/gbuffer.cpp
  passes/stage.cpp
  passes/lighting.cpp
  passes/combine.cpp
  passes/forward_blend.cpp
  passes/tonemap.cpp
  passes/ids.cpp
  passes/aov.cpp
  passes/compute.cpp
  passes/upscale.cpp
  ${EFFECT_SOURCES}
  studio.cpp
  environment/environment.cpp
  environment/dfg.cpp
  ${DFG_TABLE_CPP}
  environment/gpu_environment.cpp
  pathtrace/bsdf.cpp
  pathtrace/lights.cpp
  pathtrace/path_scene.cpp
  pathtrace/path_tracer.cpp
  output_decoder.cpp
  picker.cpp
  ladder.cpp
  renderer.cpp render_path.cpp host_stages.cpp budget.cpp refinement.cpp
  image_encode.cpp
  exr_memory.cpp
)
target_include_directories(showroom_renderer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/shaders/include)
target_link_libraries(showroom_renderer
  PUBLIC showroom_frame_graph showroom_vk showroom_scene showroom_reference showroom_core showroom_shaders Vulkan::Vulkan glm::glm
  PRIVATE TinyGLTF::TinyGLTF stb_image PkgConfig::OPENEXR PkgConfig::LIBZIP PkgConfig::DEFLATE PkgConfig::TURBOJPEG PkgConfig::WEBP)
