# The real-time core: the control loop, its periodic thread and the FIFOs that cross the
# real-time boundary. No Beast, no JSON, no sockets, no files.
add_library(telerobot_rt STATIC src/control_loop.cpp src/rt_thread.cpp src/loop_stats.cpp)
add_library(telerobot::rt ALIAS telerobot_rt)
target_include_directories(telerobot_rt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(telerobot_rt PUBLIC Boost::headers Threads::Threads)
telerobot_warnings(telerobot_rt)
