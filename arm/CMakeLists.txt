add_library(telerobot_arm INTERFACE)
add_library(telerobot::arm ALIAS telerobot_arm)
target_include_directories(telerobot_arm INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_arm INTERFACE telerobot::rt Eigen3::Eigen)
