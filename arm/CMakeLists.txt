# The arm: robot description, kinematics and the MuJoCo-simulated servo arm. MuJoCo and the
# JSON parser stay PRIVATE so that nothing above this library sees them.
# Debian's libmujoco-dev 2.2.2 exports /usr/include/libqhull_r/ as an include directory
# without depending on the package that has it, and CMake rejects a missing directory.
# MuJoCo's public headers do not need qhull, so keep only the directories that exist.
get_target_property(_telerobot_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
set(_telerobot_mujoco_existing)
foreach(dir IN LISTS _telerobot_mujoco_includes)
  if(EXISTS "${dir}")
    list(APPEND _telerobot_mujoco_existing "${dir}")
  endif()
endforeach()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_telerobot_mujoco_existing}")

add_library(telerobot_arm STATIC
  src/robot_config.cpp
  src/kinematics.cpp
  src/mjcf.cpp
  src/simulated_arm.cpp)
add_library(telerobot::arm ALIAS telerobot_arm)
target_include_directories(telerobot_arm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(telerobot_arm PUBLIC telerobot::core telerobot::rt Eigen3::Eigen
  PRIVATE mujoco::mujoco nlohmann_json::nlohmann_json)
set_target_properties(telerobot_arm PROPERTIES POSITION_INDEPENDENT_CODE ON)
telerobot_warnings(telerobot_arm)
