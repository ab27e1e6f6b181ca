# The arm's description: the robot config (config/robot.json) and its kinematics. No MuJoCo
# (the simulated plant is plant/); the JSON parser stays PRIVATE so nothing above sees it.
add_library(telerobot_arm STATIC
  src/robot_config.cpp
  src/kinematics.cpp)
add_library(telerobot::arm ALIAS telerobot_arm)
target_include_directories(telerobot_arm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telerobot_arm PUBLIC telerobot::core telerobot::rt Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(telerobot_arm PROPERTIES POSITION_INDEPENDENT_CODE ON)
telerobot_warnings(telerobot_arm)
