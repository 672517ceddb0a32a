# CPU references for the effects (Embree 3): no GPU, shared by the renderer, the ladder and the tests.
find_package(embree 3.0 REQUIRED)
add_library(showroom_reference STATIC ray_scene.cpp ao_reference.cpp shadow_reference.cpp)
target_include_directories(showroom_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(showroom_reference PUBLIC showroom_scene showroom_core glm::glm PRIVATE embree)
