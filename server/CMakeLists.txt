# telerobotd: the HTTPS/WSS front of the local controller (issue 3).
find_package(OpenSSL 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)  # sd_notify, for supervision.cpp
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)  # the MQTT publisher (issue 10)
pkg_check_modules(URING REQUIRED IMPORTED_TARGET liburing)  # batched telemetry sends (send_batch.cpp)

# Beast and Asio are compiled once (net_impl.cpp) instead of in every TU that includes them.
set(TELEROBOT_NET_DEFINES BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)

# Until the motion core's implementation lands, telerobot::control is header-only and
# nothing here could link: skip the targets rather than break the tree's build.
get_target_property(_telerobot_control_type telerobot_control TYPE)
if(_telerobot_control_type STREQUAL "INTERFACE_LIBRARY")
  message(STATUS "telerobotd: telerobot::control has no implementation yet; server targets skipped")
  return()
endif()

# Everything but main(): the integration tests and telerobotd share it.
add_library(telerobot_server STATIC
  src/net_impl.cpp
  src/server_config.cpp
  src/auth.cpp
  src/operator_lock.cpp
  src/json_body.cpp
  src/metrics.cpp
  src/api.cpp
  src/api_commands.cpp
  src/api_stream.cpp
  src/api_routes.cpp
  src/worker.cpp
  src/disk_pool.cpp
  src/connection_registry.cpp
  src/static_files.cpp
  src/stream_hub.cpp
  src/mqtt_publisher.cpp
  src/live_watchdog.cpp
  src/supervision.cpp
  src/tls.cpp
  src/local_ca.cpp
  src/listener.cpp
  src/http_request.cpp
  src/http_session.cpp
  src/cipher_sink.cpp
  src/send_batch.cpp
  src/websocket_session.cpp)
add_library(telerobot::server ALIAS telerobot_server)
telerobot_warnings(telerobot_server)
target_include_directories(telerobot_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(telerobot_server PUBLIC ${TELEROBOT_NET_DEFINES})
target_link_libraries(telerobot_server
  PUBLIC telerobot::control telerobot::wire Boost::headers OpenSSL::SSL OpenSSL::Crypto spdlog::spdlog Threads::Threads)
target_link_libraries(telerobot_server PRIVATE PkgConfig::SYSTEMD PkgConfig::MOSQUITTO PkgConfig::URING)

add_executable(telerobotd src/main.cpp)
telerobot_warnings(telerobotd)
target_link_libraries(telerobotd PRIVATE telerobot::server CLI11::CLI11)

# The load client of scripts/bench-mqtt.sh: N MQTT subscribers in one process (issue 10).
add_executable(telerobot-mqtt-load src/mqtt_load.cpp)
telerobot_warnings(telerobot-mqtt-load)
target_link_libraries(telerobot-mqtt-load PRIVATE PkgConfig::MOSQUITTO)
