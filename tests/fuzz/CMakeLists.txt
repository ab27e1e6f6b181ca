# The fuzz targets (issue 7). Each target is one LLVMFuzzerTestOneInput over what a client
# sends. Built two ways:
#  - with clang and -DTELEROBOT_BUILD_FUZZERS=ON: libFuzzer executables fuzz_<name> in
#    <build>/fuzz (scripts/fuzz.sh, under ASan and UBSan);
#  - in every build: replay_<name>, the same code with a plain main() that runs each file of
#    the seed corpus and of regressions/<name>/ once (CTest "fuzz_regressions_<name>"), so a
#    crash the fuzzer found stays fixed in the normal suite.
set(TELEROBOT_FUZZ_TARGETS http stream motion frames paths)

add_library(telerobot_fuzz_server STATIC fuzz_server.cpp)
telerobot_warnings(telerobot_fuzz_server)
target_include_directories(telerobot_fuzz_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(telerobot_fuzz_server PUBLIC telerobot::server telerobot::wire)
target_compile_definitions(telerobot_fuzz_server PUBLIC TELEROBOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

foreach(name IN LISTS TELEROBOT_FUZZ_TARGETS)
  add_executable(replay_${name} fuzz_${name}.cpp replay_main.cpp)
  telerobot_warnings(replay_${name})
  target_link_libraries(replay_${name} PRIVATE telerobot_fuzz_server)
  set_target_properties(replay_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_test(NAME fuzz_regressions_${name}
    COMMAND replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz_regressions_${name} PROPERTIES LABELS "unit;fuzz" TIMEOUT 300)
  if(TELEROBOT_BUILD_FUZZERS)
    add_executable(fuzz_${name} fuzz_${name}.cpp)
    target_link_libraries(fuzz_${name} PRIVATE telerobot_fuzz_server)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  endif()
endforeach()
