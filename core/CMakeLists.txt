# What the renderer's callers share with it, without Vulkan: frame settings, errors, limits, the
# memory budget and text escaping. protocol/ maps the wire onto these.
# Every effect's parameters: each effect declares its own in renderer/effects/<effect>_params.h;
# the list of them is generated here, so that adding one touches nothing else.
file(GLOB EFFECT_PARAM_HEADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/renderer/effects/*_params.h)
set(EFFECT_PARAM_INCLUDES "")
set(EFFECT_PARAM_LIST "")
set(EFFECT_OUTPUT_LIST "")
foreach(header ${EFFECT_PARAM_HEADERS})
  get_filename_component(stem ${header} NAME_WE)
  string(REGEX REPLACE "_params$" "" effect ${stem})
  string(APPEND EFFECT_PARAM_INCLUDES "#include \"renderer/effects/${stem}.h\"\n")
  file(READ ${header} content)
  string(FIND "${content}" "namespace showroom::effects::params" has_params)
  if(has_params GREATER_EQUAL 0)
    string(APPEND EFFECT_PARAM_LIST "      std::span<const EffectParam>(effects::params::${effect}),\n")
  endif()
  string(FIND "${content}" "namespace showroom::effects::outputs" has_outputs)
  if(has_outputs GREATER_EQUAL 0)
    string(APPEND EFFECT_OUTPUT_LIST "      std::span<const EffectOutput>(effects::outputs::${effect}),\n")
  endif()
endforeach()
configure_file(effect_params_all.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/effect_params_all.cpp @ONLY)

add_library(showroom_core STATIC settings.cpp text.cpp image_metrics.cpp ${CMAKE_CURRENT_BINARY_DIR}/effect_params_all.cpp)
# Its include root is the repository's: "core/settings.h"; a renderer header needs its full path
# (only the generated list names the effects' declarations, renderer/effects/<effect>_params.h).
target_include_directories(showroom_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(showroom_core PUBLIC nlohmann_json::nlohmann_json)
