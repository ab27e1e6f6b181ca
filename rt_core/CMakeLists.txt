add_library(telerobot_rt INTERFACE)
add_library(telerobot::rt ALIAS telerobot_rt)
target_include_directories(telerobot_rt INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(telerobot_rt INTERFACE cxx_std_20)
