# Clients of showroomd: the HTTP client library the tests, benchmark and CLI use.
add_library(showroom_client STATIC http_client.cpp)
target_include_directories(showroom_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(showroom_client PUBLIC Boost::headers Threads::Threads)
