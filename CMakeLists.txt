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
include(GNUInstallDirs)

# The libraries (caustica_dsl, caustica_engine) are always built; the program, its viewer and the
# tests are optional. The viewer is part of the program, and the tests run the program.
include(CMakeDependentOption)
option(CAUSTICA_BUILD_CLI "Build the caustica program (CLI11, nlohmann-json)" ON)
cmake_dependent_option(CAUSTICA_BUILD_VIEWER "Build the interactive viewer (GLFW, Dear ImGui); needs CAUSTICA_BUILD_CLI" ON
                       "CAUSTICA_BUILD_CLI" OFF)
cmake_dependent_option(CAUSTICA_BUILD_TESTS "Build the GoogleTest suite; needs CAUSTICA_BUILD_CLI" ON
                       "CAUSTICA_BUILD_CLI" OFF)
if(NOT CAUSTICA_BUILD_CLI)
  message(STATUS "Caustica: CAUSTICA_BUILD_CLI is OFF: the libraries only (no program, viewer or tests)")
endif()
option(CAUSTICA_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(CAUSTICA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(CAUSTICA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(glm REQUIRED)
find_package(fmt REQUIRED)
# glTF models for the scene language's meshes (Debian's libtinygltf-dev: a shared library that
# decodes the images with stb_image).
find_package(TinyGLTF REQUIRED)
find_package(Vulkan REQUIRED)
# Embree's BVH builder makes the meshes' bounding volume hierarchy (engine/src/mesh_bvh.cpp);
# Debian's libembree-dev has the package config, target `embree`.
find_package(embree 3 REQUIRED)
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
if(CAUSTICA_SANITIZE)
  # Instrumented libraries need the sanitizers' runtimes in every program that links them, those
  # built against the installed package included.
  target_link_options(caustica_dsl INTERFACE -fsanitize=address,undefined)
endif()
include(${PROJECT_SOURCE_DIR}/cmake/CausticaInstall.cmake)

if(CAUSTICA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
