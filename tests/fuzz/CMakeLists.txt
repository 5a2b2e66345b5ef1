# libFuzzer targets (CAUSTICA_FUZZ=ON, clang only): scripts/fuzz builds and runs them.
# The scene language and the engine get coverage instrumentation; the targets link the fuzzer,
# AddressSanitizer and UndefinedBehaviorSanitizer.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CAUSTICA_FUZZ needs clang: configure with CC=clang CXX=clang++")
endif()

set(CAUSTICA_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
foreach(lib caustica_dsl caustica_engine)
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
endforeach()

add_executable(fuzz_parser fuzz_parser.cpp)
target_link_libraries(fuzz_parser PRIVATE caustica_dsl)

add_executable(fuzz_check fuzz_check.cpp)
target_link_libraries(fuzz_check PRIVATE caustica_engine)

foreach(target fuzz_parser fuzz_check)
  target_compile_options(${target} PRIVATE ${CAUSTICA_FUZZ_FLAGS})
  target_link_options(${target} PRIVATE ${CAUSTICA_FUZZ_FLAGS})
endforeach()
