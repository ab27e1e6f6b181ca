# telerobotctl: the remote operator. It speaks only the public API; from the motion core it
# takes just telerobot::core (the rule for cutting legs into increments and the operator's
# sending rule), so its link line names neither MuJoCo nor the real-time core.
find_package(OpenSSL 3 REQUIRED)

# The wire client (HTTPS requests, the stream), shared by telerobotctl and the latency benchmark.
add_library(telerobot_wire_client STATIC src/net_impl.cpp src/https_client.cpp src/stream_connection.cpp)
telerobot_warnings(telerobot_wire_client)
target_compile_definitions(telerobot_wire_client PUBLIC BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
target_include_directories(telerobot_wire_client PUBLIC src)
target_link_libraries(telerobot_wire_client PUBLIC Boost::headers OpenSSL::SSL OpenSSL::Crypto
  nlohmann_json::nlohmann_json Threads::Threads)

add_executable(telerobotctl src/main.cpp src/commands.cpp)
telerobot_warnings(telerobotctl)
target_link_libraries(telerobotctl PRIVATE telerobot_wire_client telerobot::core CLI11::CLI11)

# Wire-to-loop latency (issue 9): starts a telerobotd of its own unless given --url.
add_executable(telerobot-bench-latency src/bench_latency.cpp)
telerobot_warnings(telerobot-bench-latency)
target_link_libraries(telerobot-bench-latency PRIVATE telerobot_wire_client CLI11::CLI11)
target_compile_definitions(telerobot-bench-latency PRIVATE
  TELEROBOT_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/telerobot.json")
