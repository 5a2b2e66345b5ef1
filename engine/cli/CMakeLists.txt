# The `caustica` program: one cmd_*.cpp per command (CAUSTICA_BUILD_CLI).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

file(GLOB CAUSTICA_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The viewer's sources: cmd_view.cpp and view_window.cpp need GLFW and Dear ImGui; the rest
# (view_state, view_session: edits, quality choice, file watching) needs neither and is a small
# library the tests use without a window.
list(FILTER CAUSTICA_CLI_SOURCES EXCLUDE REGEX "/cli/(cmd_view|view_[a-z_]+)\\.cpp$")
add_library(caustica_view_core STATIC ${CMAKE_CURRENT_SOURCE_DIR}/view_state.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/view_session.cpp)
target_include_directories(caustica_view_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(caustica_view_core PUBLIC caustica_engine)
target_compile_options(caustica_view_core PRIVATE -Wall -Wextra)

add_executable(caustica ${CAUSTICA_CLI_SOURCES})
target_link_libraries(caustica PRIVATE caustica_engine CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(caustica PRIVATE CAUSTICA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(caustica PRIVATE -Wall -Wextra)

if(CAUSTICA_BUILD_VIEWER)
  pkg_check_modules(GLFW3 REQUIRED IMPORTED_TARGET glfw3)
  pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
  # libimgui.a's Vulkan backend calls vk* as functions, which would bind to volk's function
  # pointers of the same names; the backend is compiled here instead, from the source Debian's
  # libimgui-dev ships, with IMGUI_IMPL_VULKAN_NO_PROTOTYPES (it loads its own pointers).
  find_file(CAUSTICA_IMGUI_VULKAN_SOURCE imgui_impl_vulkan.cpp
            PATHS /usr/share/doc/libimgui-dev/examples/backends /usr/share/imgui/backends NO_DEFAULT_PATH REQUIRED)
  find_path(CAUSTICA_IMGUI_BACKENDS imgui_impl_vulkan.h PATHS /usr/include/imgui/backends NO_DEFAULT_PATH REQUIRED)
  add_library(caustica_imgui_vulkan STATIC ${CAUSTICA_IMGUI_VULKAN_SOURCE})
  target_include_directories(caustica_imgui_vulkan PUBLIC ${CAUSTICA_IMGUI_BACKENDS})
  target_compile_definitions(caustica_imgui_vulkan PUBLIC IMGUI_IMPL_VULKAN_NO_PROTOTYPES)
  target_link_libraries(caustica_imgui_vulkan PUBLIC PkgConfig::IMGUI Vulkan::Headers)

  target_sources(caustica PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cmd_view.cpp ${CMAKE_CURRENT_SOURCE_DIR}/view_window.cpp)
  target_link_libraries(caustica PRIVATE caustica_view_core caustica_imgui_vulkan PkgConfig::IMGUI PkgConfig::GLFW3)
endif()

# The test binary (tests/) joins every tests/test_*.cpp; test_viewer.cpp needs the viewer's core.
function(caustica_link_view_tests)
  if(TARGET caustica_tests)
    target_link_libraries(caustica_tests PRIVATE caustica_view_core)
    if(CAUSTICA_BUILD_VIEWER)
      target_compile_definitions(caustica_tests PRIVATE CAUSTICA_HAS_VIEWER=1)
    endif()
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL caustica_link_view_tests)
