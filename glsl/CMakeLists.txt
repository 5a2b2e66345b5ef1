# Compiles every compute shader at build time into a header holding its SPIR-V words
# (`glslangValidator --vn`), so that nothing compiles shaders at run time and no .spv is kept.
set(CAUSTICA_SHADER_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${CAUSTICA_SHADER_DIR}/caustica/shaders)
file(GLOB CAUSTICA_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)

set(headers)
foreach(src ${CAUSTICA_SHADER_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "-" "_" var ${name})
  set(out ${CAUSTICA_SHADER_DIR}/caustica/shaders/${name}.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${GLSLANG_VALIDATOR} --quiet --target-env vulkan1.3 -I${CMAKE_CURRENT_SOURCE_DIR}
            --vn spirv_${var} --depfile ${out}.d -o ${out} ${src}
    DEPENDS ${src}
    DEPFILE ${out}.d
    COMMENT "glslang ${name}.comp"
    VERBATIM)
  list(APPEND headers ${out})
endforeach()

add_custom_target(caustica_shaders DEPENDS ${headers})
add_library(caustica_glsl INTERFACE)
add_dependencies(caustica_glsl caustica_shaders)
target_include_directories(caustica_glsl INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CAUSTICA_SHADER_DIR})
target_link_libraries(caustica_glsl INTERFACE glm::glm)
