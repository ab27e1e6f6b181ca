# Command-line programs of the motion core.
add_executable(telerobot-sim telerobot_sim.cpp)
target_link_libraries(telerobot-sim PRIVATE telerobot::control telerobot::wire CLI11::CLI11)
target_compile_definitions(telerobot-sim PRIVATE TELEROBOT_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/config/robot.json")
telerobot_warnings(telerobot-sim)

add_executable(telerobot-bench-loop bench_loop.cpp)
target_link_libraries(telerobot-bench-loop PRIVATE telerobot::control telerobot::wire CLI11::CLI11)
target_compile_definitions(telerobot-bench-loop PRIVATE TELEROBOT_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/config/robot.json")
telerobot_warnings(telerobot-bench-loop)

add_executable(telerobot-bench-plan bench_plan.cpp)
target_link_libraries(telerobot-bench-plan PRIVATE telerobot::control telerobot::wire CLI11::CLI11)
target_compile_definitions(telerobot-bench-plan PRIVATE
  TELEROBOT_DEFAULT_ROBOT="${PROJECT_SOURCE_DIR}/config/robot.json"
  TELEROBOT_PAPER_REQUEST="${PROJECT_SOURCE_DIR}/config/experiments/paper-high.json")
telerobot_warnings(telerobot-bench-plan)
