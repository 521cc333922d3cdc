# Browser tests (label browser; tests/browser/, docs/ui.md "Browser tests"): Debian's
# Chromium, headless, driven by playwright-core from web/node_modules, against a real
# swarm_server and real swarm_agent processes. Each test starts its own server on a free
# loopback port with a temp data dir, and its agents on its own DDS domain id (150+, so
# parallel test runs cannot collide), and stops every process it started on every exit
# path. Screenshots go to <build>/tests/browser/<test>/; with SWARM_DOCS_IMG=DIR in the
# environment the README screenshots (ui_editor.png, ui_live.png) are also written there.
find_program(SWARM_NODE_FOR_TESTS node)
if(NOT SWARM_NODE_FOR_TESTS OR NOT TARGET web_ui OR NOT TARGET swarm_server OR NOT TARGET swarm_agent)
  message(STATUS "browser tests: skipped (need node, the web_ui target (add_subdirectory(web) before "
                 "tests) and the swarm_server and swarm_agent targets)")
  return()
endif()

set(_browser_dir ${CMAKE_CURRENT_SOURCE_DIR}/browser)
set(_browser_tests
  # name                    script                  DDS domain
  "browser_live_replay      test_live_replay.mjs    150"
  "browser_abort_invalid    test_abort_invalid.mjs  151"
  "browser_api_reference    test_api_reference.mjs  152"
  "browser_plots_separation test_plots_separation.mjs 160"
  "browser_formation_change test_formation_change.mjs 161"
  "browser_avoidance        test_avoidance.mjs      162"
)
foreach(_spec IN LISTS _browser_tests)
  string(REGEX REPLACE " +" ";" _spec "${_spec}")
  list(GET _spec 0 _name)
  list(GET _spec 1 _script)
  list(GET _spec 2 _domain)
  add_test(NAME ${_name}
    COMMAND ${SWARM_NODE_FOR_TESTS} ${_browser_dir}/${_script}
            --server $<TARGET_FILE:swarm_server>
            --agent $<TARGET_FILE:swarm_agent>
            --web-dir ${PROJECT_SOURCE_DIR}/web/dist
            --web-src ${PROJECT_SOURCE_DIR}/web
            --source ${PROJECT_SOURCE_DIR}
            --artifacts ${CMAKE_CURRENT_BINARY_DIR}/browser/${_name}
            --domain ${_domain}
            --timeout-s 360)
  # One at a time (each flies a real swarm and renders WebGL on the CPU, SwiftShader), beside
  # a light test at most.
  set_tests_properties(${_name} PROPERTIES LABELS browser TIMEOUT 420 RESOURCE_LOCK swarm_browser
                       RESOURCE_GROUPS cpu:${SWARM_COST_HEAVY})
endforeach()
