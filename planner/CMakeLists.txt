# Non-real-time planning: paths, time scaling, the high- and low-level planners.
add_library(telerobot_planner STATIC
  src/path.cpp
  src/planning_stop.cpp
  src/timed_path.cpp
  src/scaling_grid.cpp
  src/limit_curve.cpp
  src/time_scaler.cpp
  src/trajectory_sampling.cpp
  src/limit_check.cpp
  src/planners.cpp
  src/live_planner.cpp)
add_library(telerobot::planner ALIAS telerobot_planner)
target_include_directories(telerobot_planner PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_planner PUBLIC telerobot::arm)
telerobot_warnings(telerobot_planner)
