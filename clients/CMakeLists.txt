# Clients of showroomd: the HTTP client library the tests, benchmark and CLI use; the command-line
# client; the browser configurator page, embedded into the daemon.
add_library(showroom_client STATIC http_client.cpp)
target_include_directories(showroom_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(showroom_client PUBLIC Boost::headers Threads::Threads)

set(WEB_CPP ${CMAKE_CURRENT_BINARY_DIR}/web_client_embedded.cpp)
add_custom_command(
  OUTPUT ${WEB_CPP}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/web/index.html -DOUT=${WEB_CPP} -DFN=web_client_html
          -P ${CMAKE_CURRENT_SOURCE_DIR}/web/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/embed_text.cmake
  COMMENT "embedding the web client"
  VERBATIM)
add_library(showroom_web STATIC ${WEB_CPP})
target_include_directories(showroom_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/web)

add_executable(showroom-render showroom_render.cpp)
target_link_libraries(showroom-render PRIVATE showroom_client showroom_protocol)

# The batch renderer for CI pipelines: a manifest of jobs rendered in-process (or through a daemon),
# compared with goldens.
add_library(showroom_batch_manifest STATIC batch/manifest.cpp)
target_include_directories(showroom_batch_manifest PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/batch)
target_link_libraries(showroom_batch_manifest PUBLIC showroom_protocol)
add_executable(showroom-batch batch/showroom_batch.cpp)
target_link_libraries(showroom-batch PRIVATE showroom_batch_manifest showroom_client showroom_parsers showroom_renderer showroom_protocol
                      stb_image PkgConfig::OPENEXR PkgConfig::WEBP)
