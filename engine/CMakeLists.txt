# The engine: packing of scene models for the GPU, the CPU evaluator, the Vulkan plane sweep.
# It knows nothing of the command line; the `caustica` program lives in cli/.
file(GLOB_RECURSE CAUSTICA_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(caustica_engine STATIC ${CAUSTICA_ENGINE_SOURCES})
target_include_directories(caustica_engine
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The static library's private dependencies (OpenImageIO, Embree, dl) reach its users' links as
# $<LINK_ONLY:...>: the installed package's config finds them (cmake/CausticaConfig.cmake.in).
target_link_libraries(caustica_engine PUBLIC caustica_dsl caustica_glsl Vulkan::Headers fmt::fmt
                      PRIVATE PkgConfig::OpenImageIO embree ${CMAKE_DL_LIBS})
target_compile_definitions(caustica_engine PUBLIC VK_NO_PROTOTYPES)
target_compile_features(caustica_engine PUBLIC cxx_std_20)
target_compile_options(caustica_engine PRIVATE -Wall -Wextra)
set_target_properties(caustica_engine PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME engine)
add_library(Caustica::engine ALIAS caustica_engine)

# The `caustica` program (CAUSTICA_BUILD_CLI), its viewer (CAUSTICA_BUILD_VIEWER).
if(CAUSTICA_BUILD_CLI)
  add_subdirectory(cli)
endif()
