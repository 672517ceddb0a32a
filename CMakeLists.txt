cmake_minimum_required(VERSION 3.25)
project(showroom LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# Every executable lands in the build tree's bin/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Vulkan REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(Boost 1.81 EXACT REQUIRED)
find_package(PkgConfig REQUIRED)
# libzip's CMake config references tools Debian ships separately; pkg-config needs only the -dev package.
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
# OpenImageIO's CMake config names /usr/include/opencv4, which only libopencv-dev provides.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(Threads REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)

add_subdirectory(shaders)
add_subdirectory(protocol)
add_subdirectory(renderer)
add_subdirectory(clients)
add_subdirectory(server)
add_subdirectory(bench)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
