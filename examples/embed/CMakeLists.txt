# A program that uses Caustica as an installed CMake package:
#
#   cmake --install build --prefix /opt/caustica          # in Caustica's source tree
#   cmake -S examples/embed -B embed-build -DCMAKE_PREFIX_PATH=/opt/caustica
#   cmake --build embed-build
#   embed-build/caustica_embed samples/fig4-ellipsoid.scene out width=160 height=120 slices=64
cmake_minimum_required(VERSION 3.25)
project(caustica_embed LANGUAGES CXX)

find_package(Caustica REQUIRED)

add_executable(caustica_embed main.cpp)
# Caustica::engine brings the scene language (Caustica::dsl), the include paths, C++20 and what
# the static libraries link.
target_link_libraries(caustica_embed PRIVATE Caustica::engine)
