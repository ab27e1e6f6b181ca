find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/unit/test_*.cpp is one GoogleTest executable linked against the core libraries.
file(GLOB TELEROBOT_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
list(FILTER TELEROBOT_UNIT_TESTS EXCLUDE REGEX "/test_supervision\\.cpp$")  # built below
list(FILTER TELEROBOT_UNIT_TESTS EXCLUDE REGEX "/test_disk_pool\\.cpp$")  # built below
list(FILTER TELEROBOT_UNIT_TESTS EXCLUDE REGEX "/test_stream_hub\\.cpp$")  # built below
if(TELEROBOT_SANITIZE)
  # It replaces malloc to count the loop's allocations, which the sanitizers' own allocator forbids.
  list(FILTER TELEROBOT_UNIT_TESTS EXCLUDE REGEX "/test_loop_no_allocation\\.cpp$")
endif()
foreach(src IN LISTS TELEROBOT_UNIT_TESTS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  telerobot_warnings(${name})
  target_link_libraries(${name} PRIVATE telerobot::control telerobot::wire GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(${name} PRIVATE TELEROBOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endforeach()

# It raises MuJoCo warnings and errors itself, to see where they go.
target_link_libraries(test_simulated_arm PRIVATE mujoco::mujoco)

# The systemd notifier is server code without the motion core: compile its one file with
# spdlog and libsystemd rather than link the whole telerobot::server.
if(TELEROBOT_BUILD_SERVER)
  find_package(spdlog REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
  add_executable(test_supervision unit/test_supervision.cpp ${PROJECT_SOURCE_DIR}/server/src/supervision.cpp)
  telerobot_warnings(test_supervision)
  target_include_directories(test_supervision PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
  target_link_libraries(test_supervision
    PRIVATE spdlog::spdlog PkgConfig::SYSTEMD GTest::gtest GTest::gtest_main Threads::Threads)
  set_target_properties(test_supervision PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(test_supervision DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

  # The disk's threads, likewise (their one file and spdlog).
  add_executable(test_disk_pool unit/test_disk_pool.cpp ${PROJECT_SOURCE_DIR}/server/src/disk_pool.cpp)
  telerobot_warnings(test_disk_pool)
  target_include_directories(test_disk_pool PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
  target_link_libraries(test_disk_pool PRIVATE spdlog::spdlog GTest::gtest GTest::gtest_main Threads::Threads)
  set_target_properties(test_disk_pool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(test_disk_pool DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

  # The stream hub, against the server library (its Asio and the wire code).
  add_executable(test_stream_hub unit/test_stream_hub.cpp)
  telerobot_warnings(test_stream_hub)
  target_include_directories(test_stream_hub PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
  target_link_libraries(test_stream_hub PRIVATE telerobot::server GTest::gtest GTest::gtest_main Threads::Threads)
  set_target_properties(test_stream_hub PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(test_stream_hub DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endif()

# telerobotctl's link line, as a reader should find it: no MuJoCo, no real-time core, no
# planner: only telerobot::core and the wire code.
if(TARGET telerobotctl)
  add_test(NAME telerobotctl_links_only_core_and_wire
    COMMAND sh -c "! ldd \"$0\" | grep -qi mujoco && ! nm -C \"$0\" | grep -qE 'telerobot::(rt|arm|plant|planner|control)::'"
            $<TARGET_FILE:telerobotctl>)
  set_tests_properties(telerobotctl_links_only_core_and_wire PROPERTIES LABELS unit)
endif()

# The real-time boundary as a reader should find it: what the periodic thread runs (rt_core/
# and the simulated plant, plant/) includes nothing of the description, the planner, the
# non-real-time controller or the server, and no JSON.
add_test(NAME realtime_side_includes_only_rt_core
  COMMAND sh -c "! grep -rnE '#include .(telerobot/(arm|planner|control|server)/|nlohmann|boost/(beast|asio))' rt_core plant"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(realtime_side_includes_only_rt_core PROPERTIES LABELS unit)

# The motion core knows nothing of JSON: the wire format is telerobot::wire (proto/), which
# depends on the core, not the other way. Fails, naming the lines, if a file under control/
# includes nlohmann or the wire headers.
add_test(NAME control_includes_no_json
  COMMAND sh -c "! grep -rnE '#[[:space:]]*include[[:space:]]*[<\"](nlohmann|telerobot/wire)/' \"$0\"" ${PROJECT_SOURCE_DIR}/control)
set_tests_properties(control_includes_no_json PROPERTIES LABELS unit)

# telerobot-bench-plan, briefly: its JSON has the four cases with their figures (a smoke
# test; the speed is what the benchmark prints, never a pass/fail criterion).
add_test(NAME bench_plan_prints_four_cases
  COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:telerobot-bench-plan>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_plan.cmake)
set_tests_properties(bench_plan_prints_four_cases PROPERTIES LABELS unit TIMEOUT 300)

if(TELEROBOT_BUILD_SERVER AND TARGET telerobot::server)
  add_subdirectory(fuzz)
endif()

# A command run with system calls refused as by a container's seccomp profile
# (tools/deny_syscall.c), for tests/integration/stream_writes.test.mjs.
enable_language(C)
add_executable(telerobot-test-deny-syscall tools/deny_syscall.c)
set_target_properties(telerobot-test-deny-syscall PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# A file on a disk that hangs (tools/stall_file.c, FUSE), for tests/integration/disk.test.mjs.
find_package(PkgConfig)
if(PKG_CONFIG_FOUND)
  pkg_check_modules(FUSE3 IMPORTED_TARGET fuse3)
endif()
if(FUSE3_FOUND)
  add_executable(telerobot-test-stall-file tools/stall_file.c)
  target_link_libraries(telerobot-test-stall-file PRIVATE PkgConfig::FUSE3 Threads::Threads)
  set_target_properties(telerobot-test-stall-file PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
else()
  message(STATUS "fuse3 not found: disk.test.mjs cannot hang a disk (install libfuse3-dev)")
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/integration/CMakeLists.txt)
  add_subdirectory(integration)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/browser/CMakeLists.txt)
  add_subdirectory(browser)
endif()
