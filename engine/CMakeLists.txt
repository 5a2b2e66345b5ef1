# The engine: packing of scene models for the GPU, the CPU evaluator, the Vulkan plane sweep.
# It knows nothing of the command line; the `caustica` program lives in cli/.
file(GLOB CAUSTICA_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(caustica_engine STATIC ${CAUSTICA_ENGINE_SOURCES})
target_include_directories(caustica_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(caustica_engine PUBLIC caustica_dsl caustica_glsl Vulkan::Headers fmt::fmt
                      PRIVATE PkgConfig::OpenImageIO ${CMAKE_DL_LIBS})
target_compile_definitions(caustica_engine PUBLIC VK_NO_PROTOTYPES)
target_compile_options(caustica_engine PRIVATE -Wall -Wextra)
set_target_properties(caustica_engine PROPERTIES POSITION_INDEPENDENT_CODE ON)

file(GLOB CAUSTICA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(caustica ${CAUSTICA_CLI_SOURCES})
target_link_libraries(caustica PRIVATE caustica_engine CLI11::CLI11)
target_compile_options(caustica PRIVATE -Wall -Wextra)
