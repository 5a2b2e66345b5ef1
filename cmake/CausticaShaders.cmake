# caustica_compile_shaders(<target> OUTPUT_DIR <dir> SOURCES <file.comp>... INCLUDE_DIRS <dir>...)
#
# Compiles each compute shader at build time into <dir>/<name>.h, a header holding its SPIR-V
# words as `spirv_<name>` (`glslangValidator --vn`), so that nothing compiles shaders at run time
# and no .spv is kept. <target> builds them all; a shader is rebuilt when it or any file it
# includes changes (glslang's depfile).
function(caustica_compile_shaders target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "OUTPUT_DIR" "SOURCES;INCLUDE_DIRS")
  file(MAKE_DIRECTORY ${arg_OUTPUT_DIR})
  set(includes)
  foreach(dir ${arg_INCLUDE_DIRS})
    list(APPEND includes -I${dir})
  endforeach()
  set(headers)
  foreach(src ${arg_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    string(REPLACE "-" "_" var ${name})
    set(out ${arg_OUTPUT_DIR}/${name}.h)
    add_custom_command(
      OUTPUT ${out}
      COMMAND ${GLSLANG_VALIDATOR} --quiet --target-env vulkan1.3 ${includes}
              --vn spirv_${var} --depfile ${out}.d -o ${out} ${src}
      DEPENDS ${src}
      DEPFILE ${out}.d
      COMMENT "glslang ${name}.comp"
      VERBATIM)
    list(APPEND headers ${out})
  endforeach()
  add_custom_target(${target} DEPENDS ${headers})
endfunction()
