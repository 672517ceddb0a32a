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
# OpenImageIO's CMake config names /usr/include/opencv4, which only libopencv-dev provides. Only
# the tests, showroom-batch and showroom-bench link it: its 260 libraries cost a process ~300 ms
# of dynamic linking at start, so the daemon reads and writes images with the libraries below.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# The display encoders (renderer/image_encode.cpp): PNG through libdeflate, JPEG through
# libjpeg-turbo, WebP through libwebp; OpenEXR writes EXR frames and reads EXR environments;
# libpng and libjpeg-turbo decode the scenes' textures; stb_image (Debian's libstb, which tinygltf
# links too) decodes Radiance HDR environments.
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
find_library(STB_LIBRARY NAMES stb REQUIRED)
find_path(STB_INCLUDE_DIR stb/stb_image.h REQUIRED)
add_library(stb_image INTERFACE)
target_link_libraries(stb_image INTERFACE ${STB_LIBRARY})
target_include_directories(stb_image INTERFACE ${STB_INCLUDE_DIR})
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
find_package(Threads REQUIRED)
if(NOT SHOWROOM_FUZZ)
  find_package(prometheus-cpp CONFIG REQUIRED)  # Debian's prometheus-cpp-dev: GET /metrics
endif()
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)

# -DSHOWROOM_SANITIZE=address,undefined: every target built with those sanitizers (scripts/test.sh
# runs the tests that do not render this way; lavapipe under ASan is slow).
set(SHOWROOM_SANITIZE "" CACHE STRING "comma list of -fsanitize= checks for every target")
if(SHOWROOM_SANITIZE)
  add_compile_options(-fsanitize=${SHOWROOM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SHOWROOM_SANITIZE})
endif()

# -DSHOWROOM_FUZZ=ON (with clang): only the libFuzzer targets and what they parse with
# (scripts/fuzz.sh).
option(SHOWROOM_FUZZ "build the libFuzzer targets in tests/fuzz instead of the daemon" OFF)
if(SHOWROOM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for the libraries, not only the targets
  add_subdirectory(core)
  add_subdirectory(protocol)
  add_subdirectory(renderer/scene)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(core)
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
