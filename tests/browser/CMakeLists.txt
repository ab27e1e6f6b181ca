# Browser tests of the operator console (issue 4): playwright-core drives Debian's Chromium (headless)
# against the real telerobotd. Needs `npm ci` in web/ and /usr/bin/chromium (scripts/deps/apt-web.txt).
find_program(TELEROBOT_NODE_EXE node)
if(NOT TELEROBOT_NODE_EXE)
  message(STATUS "node not found: the browser tests are not registered")
  return()
endif()
if(NOT TARGET telerobotd)
  message(STATUS "telerobotd is not built: the browser tests are not registered")
  return()
endif()

# console: the console's main flows; operator: E-STOP banner, inputs, plots, jog, observers, phone
# (issue 11); connection: a killed and restarted server (its own telerobotd).
# fleet: the fleet page (issue 10), two telerobotd and a mosquitto of its own.
# zones: the safety zones in the 3D view and the waypoint editor (issue 8).
foreach(name console operator connection fleet zones)
  add_test(NAME browser_${name}
    COMMAND ${TELEROBOT_NODE_EXE} --test ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(browser_${name} PROPERTIES
    ENVIRONMENT "TELEROBOTD=$<TARGET_FILE:telerobotd>"
    TIMEOUT 900
    LABELS browser
    RUN_SERIAL TRUE)
endforeach()
