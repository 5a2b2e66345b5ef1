# One GoogleTest binary; every tests/test_*.cpp joins it. Vulkan tests run with the validation
# layer on (the fixtures in vk_test.hpp fail a test on any validation message).
file(GLOB CAUSTICA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(caustica_tests ${CAUSTICA_TEST_SOURCES})

# The shaders only the tests run (tests/shaders/*.comp), compiled as the engine's are, into
# <caustica/test_shaders/NAME.h>; they may include the engine's shared ones (glsl/common/) and
# the reference's layout (glsl/reference/reference_shared.h).
set(CAUSTICA_TEST_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(GLOB CAUSTICA_TEST_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/*.comp)
caustica_compile_shaders(caustica_test_shaders
  OUTPUT_DIR ${CAUSTICA_TEST_SHADER_DIR}/caustica/test_shaders
  SOURCES ${CAUSTICA_TEST_SHADER_SOURCES}
  INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/glsl/common ${PROJECT_SOURCE_DIR}/glsl/reference)
add_dependencies(caustica_tests caustica_test_shaders)
target_include_directories(caustica_tests PRIVATE ${CAUSTICA_TEST_SHADER_DIR})
find_package(nlohmann_json REQUIRED)
target_link_libraries(caustica_tests PRIVATE caustica_engine GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(caustica_tests PRIVATE
  CAUSTICA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CAUSTICA_BINARY="$<TARGET_FILE:caustica>")
add_dependencies(caustica_tests caustica)
# test_install.cpp installs this build and builds examples/embed against it, with the same CMake,
# generator, configuration and compiler. The libraries and the program it installs are built
# before the test binary (it links them, and depends on the program).
set_property(SOURCE test_install.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  CAUSTICA_CMAKE_COMMAND="${CMAKE_COMMAND}"
  CAUSTICA_CMAKE_GENERATOR="${CMAKE_GENERATOR}"
  CAUSTICA_BUILD_DIR="${PROJECT_BINARY_DIR}"
  CAUSTICA_BUILD_CONFIG="$<CONFIG>"
  CAUSTICA_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}"
  CAUSTICA_CXX_COMPILER="${CMAKE_CXX_COMPILER}"
  CAUSTICA_CXX_LAUNCHER="${CMAKE_CXX_COMPILER_LAUNCHER}")
include(GoogleTest)
# NO_PRETTY_VALUES: the parametrized tests name their cases, and the ctest names are GoogleTest's
# own (Stability/PlaneCount.AbsorptionIsExactAtEveryPlaneCount/8Planes), without each case's value
# appended as a "# GetParam() = ..." comment.
gtest_discover_tests(caustica_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES
  PROPERTIES ENVIRONMENT "CAUSTICA_VALIDATE=1;VK_LAYER_ENABLES=VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT")

# libFuzzer targets (clang): tests/fuzz, run by scripts/fuzz.
if(CAUSTICA_FUZZ)
  add_subdirectory(fuzz)
endif()
