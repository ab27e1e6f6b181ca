# telerobotctl: the remote operator (issue 3). Speaks only the public API, so it needs no
# part of the motion core.
find_package(OpenSSL 3 REQUIRED)

add_executable(telerobotctl
  src/main.cpp
  src/net_impl.cpp
  src/https_client.cpp
  src/stream_connection.cpp
  src/increments.cpp
  src/commands.cpp)
telerobot_warnings(telerobotctl)
target_compile_definitions(telerobotctl PRIVATE BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
target_link_libraries(telerobotctl PRIVATE Boost::headers OpenSSL::SSL OpenSSL::Crypto nlohmann_json::nlohmann_json
  CLI11::CLI11 Threads::Threads)

# The pure part (cutting legs into increments) as its own small library for unit tests.
add_library(telerobot_ctl_increments STATIC src/increments.cpp)
telerobot_warnings(telerobot_ctl_increments)
target_include_directories(telerobot_ctl_increments PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
