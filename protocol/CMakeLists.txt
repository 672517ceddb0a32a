# Request parameters and error types, defined once; used by the server, the renderer and clients.
add_library(showroom_protocol STATIC render_params.cpp openapi.cpp ladder.cpp routes.cpp api_reference.cpp)
target_include_directories(showroom_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(showroom_protocol PUBLIC showroom_core nlohmann_json::nlohmann_json)
