add_library(telerobot_planner INTERFACE)
add_library(telerobot::planner ALIAS telerobot_planner)
target_include_directories(telerobot_planner INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_planner INTERFACE telerobot::arm)
