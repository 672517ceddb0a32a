# What the renderer's callers share with it, without Vulkan: frame settings, errors, limits, the
# memory budget and text escaping. protocol/ maps the wire onto these.
add_library(showroom_core STATIC settings.cpp text.cpp image_metrics.cpp)
target_include_directories(showroom_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(showroom_core PUBLIC nlohmann_json::nlohmann_json)
