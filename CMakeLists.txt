cmake_minimum_required(VERSION 3.25)
project(caustica VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(CAUSTICA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CAUSTICA_BUILD_VIEWER "Build the interactive viewer (GLFW, Dear ImGui)" ON)
option(CAUSTICA_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(CAUSTICA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(CAUSTICA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(glm REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Vulkan REQUIRED)
# Debian's OpenImageIO CMake package points at OpenCV and PyImath files it does not depend on;
# its pkg-config file is self-contained.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OpenImageIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/CausticaShaders.cmake)

add_compile_definitions(CAUSTICA_VERSION="${PROJECT_VERSION}")

add_subdirectory(dsl)
add_subdirectory(glsl)
add_subdirectory(engine)

if(CAUSTICA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
