# The simulated plant: the MuJoCo arm with its servo amplifiers, encoders and D/A converters,
# behind the real-time core's servo interface. The periodic thread runs this code (through
# rt::ServoInterface) where real servo hardware would sit; it knows the arm only through the
# plain PlantConfig, and depends on nothing above the real-time core. MuJoCo stays PRIVATE.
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

add_library(telerobot_plant STATIC src/mjcf.cpp src/simulated_arm.cpp)
add_library(telerobot::plant ALIAS telerobot_plant)
target_include_directories(telerobot_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# core only for telerobot::Error (a value type of the shared component).
target_link_libraries(telerobot_plant PUBLIC telerobot::rt PRIVATE telerobot::core mujoco::mujoco)
set_target_properties(telerobot_plant PROPERTIES POSITION_INDEPENDENT_CODE ON)
telerobot_warnings(telerobot_plant)
