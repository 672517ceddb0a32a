# GLSL -> SPIR-V at build time: a shader error fails the build. The SPIR-V words are
# embedded into the renderer as C arrays (shaders_embedded.cpp), so the daemon needs no files at run time.
# Every shader in this folder (an effect adds its own file; nothing here names it).
file(GLOB SHADER_SOURCES RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *.vert *.frag *.comp)
list(SORT SHADER_SOURCES)
file(GLOB SHADER_INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/include/*.glsl ${CMAKE_CURRENT_SOURCE_DIR}/include/*.h)
set(SPV_OUTPUTS)
foreach(src ${SHADER_SOURCES})
  string(REPLACE "." "_" name ${src})
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${name}.spv)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${GLSLANG_VALIDATOR} --target-env vulkan1.3 -I${CMAKE_CURRENT_SOURCE_DIR}/include
            -o ${out} ${CMAKE_CURRENT_SOURCE_DIR}/${src}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${src} ${SHADER_INCLUDES}
    COMMENT "glslang ${src}"
    VERBATIM)
  list(APPEND SPV_OUTPUTS ${out})
endforeach()

set(EMBED_CPP ${CMAKE_CURRENT_BINARY_DIR}/shaders_embedded.cpp)
string(REPLACE ";" "," SHADER_NAME_LIST "${SHADER_SOURCES}")
add_custom_command(
  OUTPUT ${EMBED_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${EMBED_CPP} -DSPV_DIR=${CMAKE_CURRENT_BINARY_DIR}
          -DNAMES=${SHADER_NAME_LIST} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_spirv.cmake
  DEPENDS ${SPV_OUTPUTS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_spirv.cmake
  COMMENT "embedding SPIR-V"
  VERBATIM)
add_library(showroom_shaders STATIC ${EMBED_CPP})
target_include_directories(showroom_shaders PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
