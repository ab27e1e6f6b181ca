# The wire format: the JSON schemas and openapi.json beside the code that reads and writes
# those forms (telerobot::wire::to_json, *_from_json). It depends on the motion core's value
# types; the core does not depend on it.
add_library(telerobot_wire STATIC src/json_io.cpp)
add_library(telerobot::wire ALIAS telerobot_wire)
target_include_directories(telerobot_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_wire PUBLIC telerobot::control nlohmann_json::nlohmann_json)
telerobot_warnings(telerobot_wire)
