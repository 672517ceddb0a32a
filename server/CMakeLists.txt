add_library(showroom_server STATIC server.cpp http_session.cpp render_handlers.cpp store_handlers.cpp stream_handlers.cpp auth.cpp stream_session.cpp render_queue.cpp render_service.cpp scene_store.cpp scene_archive.cpp environment_store.cpp
            metrics.cpp cache_dir.cpp)
target_include_directories(showroom_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(showroom_server PUBLIC showroom_parsers showroom_renderer showroom_protocol showroom_client showroom_web Boost::headers Threads::Threads)
target_link_libraries(showroom_server PRIVATE prometheus-cpp::core)

add_executable(showroomd main.cpp)
target_link_libraries(showroomd PRIVATE showroom_server)
