# The value types and rules that both sides of the network share: points, errors, the
# paper's rule for cutting legs into increments and the remote operator's sending rule.
# No MuJoCo, no real-time core, no sockets: telerobotctl links this and its wire code only.
add_library(telerobot_core STATIC src/increments.cpp src/operator_model.cpp src/safety_zones.cpp)
add_library(telerobot::core ALIAS telerobot_core)
target_include_directories(telerobot_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_core PUBLIC Eigen3::Eigen)
set_target_properties(telerobot_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
telerobot_warnings(telerobot_core)
