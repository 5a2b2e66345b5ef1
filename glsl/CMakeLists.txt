# The engine's compute shaders, each compiled into a header holding its SPIR-V words
# (cmake/CausticaShaders.cmake). The shaders only the tests run live in tests/shaders.
set(CAUSTICA_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(GLOB CAUSTICA_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
caustica_compile_shaders(caustica_shaders
  OUTPUT_DIR ${CAUSTICA_SHADER_DIR}/caustica/shaders
  SOURCES ${CAUSTICA_SHADER_SOURCES}
  INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR})

add_library(caustica_glsl INTERFACE)
add_dependencies(caustica_glsl caustica_shaders)
target_include_directories(caustica_glsl INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CAUSTICA_SHADER_DIR})
target_link_libraries(caustica_glsl INTERFACE glm::glm)
