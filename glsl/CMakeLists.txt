# The engine's compute shaders, each compiled into a header holding its SPIR-V words
# (cmake/CausticaShaders.cmake), in three folders: common/ (the headers shared with C++ and the
# GLSL both renderers include: the scene, its evaluation, shading, the crossing search), sweep/
# (the plane sweep's light and view passes) and reference/ (the reference path tracer). A shader
# includes the files of its own folder by their names and those of common/ through -I. The
# shaders only the tests run live in tests/shaders.
set(CAUSTICA_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(CAUSTICA_GLSL_COMMON ${CMAKE_CURRENT_SOURCE_DIR}/common)
file(GLOB CAUSTICA_SWEEP_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep/*.comp)
file(GLOB CAUSTICA_REFERENCE_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reference/*.comp)
caustica_compile_shaders(caustica_sweep_shaders
  OUTPUT_DIR ${CAUSTICA_SHADER_DIR}/caustica/shaders
  SOURCES ${CAUSTICA_SWEEP_SHADERS}
  INCLUDE_DIRS ${CAUSTICA_GLSL_COMMON})
caustica_compile_shaders(caustica_reference_shaders
  OUTPUT_DIR ${CAUSTICA_SHADER_DIR}/caustica/shaders
  SOURCES ${CAUSTICA_REFERENCE_SHADERS}
  INCLUDE_DIRS ${CAUSTICA_GLSL_COMMON})

# C++ includes the shared headers by their names (<caustica_shared.h>, <reference_shared.h>, ...)
# and the compiled shaders as <caustica/shaders/NAME.h>. Only the engine's sources include the
# compiled shaders (they are built into the library); the engine's public headers include the
# shared headers, which are installed into include/caustica/glsl.
add_library(caustica_glsl INTERFACE)
add_dependencies(caustica_glsl caustica_sweep_shaders caustica_reference_shaders)
target_include_directories(caustica_glsl INTERFACE
  $<BUILD_INTERFACE:${CAUSTICA_GLSL_COMMON}> $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/reference>
  $<BUILD_INTERFACE:${CAUSTICA_SHADER_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/caustica/glsl>)
target_link_libraries(caustica_glsl INTERFACE glm::glm)
set_target_properties(caustica_glsl PROPERTIES EXPORT_NAME glsl)
add_library(Caustica::glsl ALIAS caustica_glsl)
