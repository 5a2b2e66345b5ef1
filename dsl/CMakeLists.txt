# The scene language: tokens -> syntax tree -> validated scene model. Knows nothing of Vulkan.
file(GLOB CAUSTICA_DSL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(caustica_dsl STATIC ${CAUSTICA_DSL_SOURCES})
target_include_directories(caustica_dsl
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(caustica_dsl PUBLIC glm::glm fmt::fmt PRIVATE TinyGLTF::TinyGLTF)
target_compile_features(caustica_dsl PUBLIC cxx_std_20)
target_compile_options(caustica_dsl PRIVATE -Wall -Wextra)
set_target_properties(caustica_dsl PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME dsl)
add_library(Caustica::dsl ALIAS caustica_dsl)
