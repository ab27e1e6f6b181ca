# telerobotctl: the remote operator. It speaks only the public API; from the motion core it
# takes just telerobot::core (the rule for cutting legs into increments and the operator's
# sending rule), so its link line names neither MuJoCo nor the real-time core.
find_package(OpenSSL 3 REQUIRED)

add_executable(telerobotctl
  src/main.cpp
  src/net_impl.cpp
  src/https_client.cpp
  src/stream_connection.cpp
  src/commands.cpp)
telerobot_warnings(telerobotctl)
target_compile_definitions(telerobotctl PRIVATE BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
target_link_libraries(telerobotctl PRIVATE telerobot::core Boost::headers OpenSSL::SSL OpenSSL::Crypto
  nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
