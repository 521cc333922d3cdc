# Browser UI benchmark (docs/benchmarks.md "Web UI", docs/ui.md "50 agents"); included by
# bench/CMakeLists.txt. Not a test and not in ALL: `cmake --build build -t bench_ui_agents`
# runs tests/browser/bench_ui_agents.mjs with its defaults (10 then 50 real agents, a 30 s
# window each, headless Chromium) and writes build/bench/ui_agents.json. For other options,
# run the script with node directly (the command is in its header and in docs/benchmarks.md).
find_program(SWARM_NODE_FOR_BENCH node)
if(NOT SWARM_NODE_FOR_BENCH OR NOT TARGET web_ui OR NOT TARGET swarm_server OR NOT TARGET swarm_agent)
  message(STATUS "bench_ui_agents: skipped (needs node and the web_ui, swarm_server and swarm_agent targets)")
  return()
endif()
add_custom_target(bench_ui_agents
  COMMAND ${SWARM_NODE_FOR_BENCH} ${PROJECT_SOURCE_DIR}/tests/browser/bench_ui_agents.mjs
          --server $<TARGET_FILE:swarm_server>
          --agent $<TARGET_FILE:swarm_agent>
          --web-dir ${PROJECT_SOURCE_DIR}/web/dist
          --web-src ${PROJECT_SOURCE_DIR}/web
          --source ${PROJECT_SOURCE_DIR}
          --out ${CMAKE_CURRENT_BINARY_DIR}/ui_agents.json
  DEPENDS web_ui swarm_server swarm_agent
  USES_TERMINAL
  COMMENT "bench_ui_agents: the live view with 10 and 50 real agents (about 5 minutes)")

# The replay of a recorded 200-agent mission (docs/benchmarks.md "Web UI: 200 agents,
# replayed"): records missions/grid_200.json with 4 agent hosts, then measures the frame
# time of its replay in headless Chromium; writes build/bench/ui_replay.json (about 3 minutes).
add_custom_target(bench_ui_replay
  COMMAND ${SWARM_NODE_FOR_BENCH} ${PROJECT_SOURCE_DIR}/tests/browser/bench_ui_replay.mjs
          --server $<TARGET_FILE:swarm_server>
          --agent $<TARGET_FILE:swarm_agent>
          --web-dir ${PROJECT_SOURCE_DIR}/web/dist
          --web-src ${PROJECT_SOURCE_DIR}/web
          --source ${PROJECT_SOURCE_DIR}
          --window-s 20
          --out ${CMAKE_CURRENT_BINARY_DIR}/ui_replay.json
  DEPENDS web_ui swarm_server swarm_agent
  USES_TERMINAL
  COMMENT "bench_ui_replay: a recorded 200-agent mission replayed in the browser (about 3 minutes)")
