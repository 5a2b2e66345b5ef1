# `cmake --install BUILD --prefix P`: the libraries, their public headers, the `caustica` program
# (when built) and the CMake package `find_package(Caustica)` reads:
#
#   P/include/caustica/...                 dsl/include, engine/include
#   P/include/caustica/glsl/*.h            the headers C++ shares with the shaders (caustica_shared.h, ...)
#   P/lib/libcaustica_dsl.a, libcaustica_engine.a   (the shaders are compiled into the engine)
#   P/lib/cmake/Caustica/                  CausticaConfig.cmake, CausticaConfigVersion.cmake, CausticaTargets*.cmake
#   P/bin/caustica
#
# The exported targets are Caustica::dsl, Caustica::engine and Caustica::glsl (the shared
# headers' interface target, linked by the engine); the build tree has the same names as aliases.
include(CMakePackageConfigHelpers)

set(CAUSTICA_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/Caustica)

# The targets' include directories in the installed tree are their $<INSTALL_INTERFACE:...>.
install(TARGETS caustica_dsl caustica_engine caustica_glsl EXPORT CausticaTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/dsl/include/ ${PROJECT_SOURCE_DIR}/engine/include/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Only the C++ headers of the shaders' folders (the public headers include caustica_shared.h and
# reference_shared.h): the .glsl and .comp files are compiled into the engine at build time.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/glsl/common/ ${PROJECT_SOURCE_DIR}/glsl/reference/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/caustica/glsl FILES_MATCHING PATTERN "*.h")
if(TARGET caustica)
  install(TARGETS caustica RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(EXPORT CausticaTargets NAMESPACE Caustica:: DESTINATION ${CAUSTICA_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/CausticaConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/CausticaConfig.cmake
                              INSTALL_DESTINATION ${CAUSTICA_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/CausticaConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/CausticaConfig.cmake ${PROJECT_BINARY_DIR}/CausticaConfigVersion.cmake
        DESTINATION ${CAUSTICA_INSTALL_CMAKEDIR})
