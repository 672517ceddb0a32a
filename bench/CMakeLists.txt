add_executable(showroom-bench showroom_bench.cpp)
target_link_libraries(showroom-bench PRIVATE showroom_renderer showroom_server PkgConfig::OIIO)

add_executable(showroom-soak soak.cpp mix.cpp)
target_include_directories(showroom-soak PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(showroom-soak PRIVATE showroom_client Boost::headers Threads::Threads)
target_compile_definitions(showroom-soak PRIVATE SHOWROOMD_PATH="$<TARGET_FILE:showroomd>")
add_dependencies(showroom-soak showroomd)

add_executable(showroom-ladder showroom_ladder.cpp)
target_link_libraries(showroom-ladder PRIVATE showroom_renderer showroom_protocol)
