# Request parameters and error types, defined once; used by the server, the renderer and clients.
add_library(showroom_protocol STATIC render_params.cpp query_decode.cpp options.cpp material_override.cpp openapi.cpp ladder.cpp routes.cpp api_reference.cpp)
target_include_directories(showroom_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(showroom_protocol PUBLIC showroom_core nlohmann_json::nlohmann_json)

# The wire's parsers that know the scene (stream messages against a scene's names and bounds,
# multipart scene uploads), without a socket or a GPU: the fuzz targets and the sanitizer tests use them.
add_library(showroom_parsers STATIC multipart.cpp stream_messages.cpp)
target_link_libraries(showroom_parsers PUBLIC showroom_scene showroom_protocol)
