# The non-real-time side of the local controller: the motion engine between the planner and
# the real-time core, records and summaries, lockstep runs and the wall-clock Controller the
# server uses. No JSON: the wire format is telerobot::wire (proto/), which depends on this.
add_library(telerobot_control STATIC
  src/controller.cpp src/local_loop.cpp src/lockstep.cpp src/motion_engine.cpp src/motion_engine_live.cpp src/motion_planning.cpp
  src/sample_feeder.cpp src/live_session.cpp src/motion_observer.cpp src/path_checks.cpp src/motion_history.cpp
  src/record.cpp src/simulated_operator.cpp src/summary.cpp src/types.cpp)
add_library(telerobot::control ALIAS telerobot_control)
target_include_directories(telerobot_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_control PUBLIC telerobot::planner telerobot::plant telerobot::rt Threads::Threads)
telerobot_warnings(telerobot_control)
