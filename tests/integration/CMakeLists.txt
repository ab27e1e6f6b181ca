# Integration tests (issue 3): a real telerobotd over TLS on loopback, driven by Node's test
# runner (https, ws), curl and telerobotctl. Needs `npm ci` in this directory first
# (scripts/setup.sh does it).
find_program(TELEROBOT_NODE_EXE node)
if(NOT TELEROBOT_NODE_EXE OR NOT TARGET telerobotd OR NOT TARGET telerobotctl)
  message(STATUS "integration tests skipped: need node, telerobotd and telerobotctl")
  return()
endif()

add_test(NAME integration_npm_deps
  COMMAND sh -c "test -d node_modules/ws && test -d node_modules/ajv || { echo 'run: npm ci --prefix tests/integration'; exit 1; }"
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(integration_npm_deps PROPERTIES FIXTURES_SETUP telerobot_npm LABELS integration)

# mqtt (issue 10) starts its own mosquitto (Debian's) on a free loopback port.
# disk hangs a disk with tests/tools/stall_file.c (FUSE; root). stream_writes refuses io_uring
# with tests/tools/deny_syscall.c.
set(TELEROBOT_STALL_FILE "")
if(TARGET telerobot-test-stall-file)
  set(TELEROBOT_STALL_FILE "$<TARGET_FILE:telerobot-test-stall-file>")
endif()
foreach(suite routes bad_input motion stream stream_writes records limits hostile estop_reach authz bounded network operator_motion mqtt load
    bench_latency disk)
  add_test(NAME integration_${suite}
    COMMAND ${TELEROBOT_NODE_EXE} --test ${CMAKE_CURRENT_SOURCE_DIR}/${suite}.test.mjs
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(integration_${suite} PROPERTIES
    LABELS integration TIMEOUT 240 RESOURCE_LOCK telerobotd FIXTURES_REQUIRED telerobot_npm
    ENVIRONMENT "TELEROBOTD=$<TARGET_FILE:telerobotd>;TELEROBOTCTL=$<TARGET_FILE:telerobotctl>;TELEROBOT_SOURCE_DIR=${PROJECT_SOURCE_DIR};TELEROBOT_BENCH_LATENCY=$<TARGET_FILE:telerobot-bench-latency>;TELEROBOT_STALL_FILE=${TELEROBOT_STALL_FILE};TELEROBOT_DENY_SYSCALL=$<TARGET_FILE:telerobot-test-deny-syscall>")
endforeach()
