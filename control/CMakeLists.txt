add_library(telerobot_control INTERFACE)
add_library(telerobot::control ALIAS telerobot_control)
target_include_directories(telerobot_control INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_control INTERFACE telerobot::planner nlohmann_json::nlohmann_json)
