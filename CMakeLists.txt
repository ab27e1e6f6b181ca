cmake_minimum_required(VERSION 3.25)
project(telerobot VERSION 0.1.0 LANGUAGES CXX)

option(TELEROBOT_BUILD_TESTS "Build the unit and integration tests" ON)
option(TELEROBOT_BUILD_SERVER "Build telerobotd and telerobotctl (needs Boost 1.81 and OpenSSL)" ON)
option(TELEROBOT_BUILD_FUZZERS "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)
set(TELEROBOT_SANITIZE "" CACHE STRING "Instrument every target: address,undefined or thread (scripts/sanitize.sh)")

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

include(cmake/TelerobotWarnings.cmake)

if(TELEROBOT_SANITIZE)
  # Any report fails the run: UBSan aborts instead of printing and going on.
  add_compile_options(-fsanitize=${TELEROBOT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${TELEROBOT_SANITIZE})
endif()
if(TELEROBOT_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(mujoco REQUIRED)
find_package(Boost 1.81 EXACT REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(core)
add_subdirectory(rt_core)
add_subdirectory(arm)
add_subdirectory(plant)
add_subdirectory(planner)
add_subdirectory(control)
add_subdirectory(proto)
add_subdirectory(apps)
if(TELEROBOT_BUILD_SERVER)
  add_subdirectory(server)
  add_subdirectory(client)
endif()

if(TELEROBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Formatting check: `cmake --build build --target format-check` (and `format` to apply).
file(GLOB_RECURSE TELEROBOT_ALL_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/core/*.[ch]pp ${PROJECT_SOURCE_DIR}/rt_core/*.[ch]pp ${PROJECT_SOURCE_DIR}/arm/*.[ch]pp
  ${PROJECT_SOURCE_DIR}/planner/*.[ch]pp ${PROJECT_SOURCE_DIR}/control/*.[ch]pp ${PROJECT_SOURCE_DIR}/proto/*.[ch]pp
  ${PROJECT_SOURCE_DIR}/apps/*.[ch]pp ${PROJECT_SOURCE_DIR}/server/*.[ch]pp
  ${PROJECT_SOURCE_DIR}/client/*.[ch]pp ${PROJECT_SOURCE_DIR}/tests/*.[ch]pp)
find_program(CLANG_FORMAT_EXE clang-format)
if(CLANG_FORMAT_EXE)
  add_custom_target(format-check COMMAND ${CLANG_FORMAT_EXE} --dry-run --Werror ${TELEROBOT_ALL_SOURCES}
    COMMENT "Checking C++ formatting")
  add_custom_target(format COMMAND ${CLANG_FORMAT_EXE} -i ${TELEROBOT_ALL_SOURCES} COMMENT "Formatting C++")
endif()
