# web/: the browser UI (docs/ui.md), built with npm + Vite into web/dist, which swarm_server
# serves at / (--web-dir). Target `web_ui`; in ALL only when npm is found.
#
# `npm ci` runs only when web/node_modules is missing or older than package-lock.json
# (cmake/build_ui.cmake checks); `npm run build` runs when any source below changes. The
# sources are listed explicitly (no GLOB): add new files here.
find_program(SWARM_NPM_EXECUTABLE npm)
find_program(SWARM_NODE_EXECUTABLE node)

set(SWARM_WEB_SOURCES
  package.json
  package-lock.json
  index.html
  reference/index.html
  reference/init.js
  tsconfig.json
  vite.config.ts
  src/main.ts
  src/api.ts
  src/agents.ts
  src/dom.ts
  src/editor.ts
  src/errorpath.ts
  src/formationform.ts
  src/formfields.ts
  src/history.ts
  src/json.ts
  src/live.ts
  src/mission.ts
  src/missionedit.ts
  src/missionform.ts
  src/missionview.ts
  src/plots.ts
  src/preview.ts
  src/scene.ts
  src/stats.ts
  src/style.css
  src/telemetry.ts
  src/trajectory.ts
  src/trajectoryform.ts
  src/trails.ts
  src/separation.ts
  src/avoidance.ts
  src/formationchange.ts
  ${PROJECT_SOURCE_DIR}/missions/paper_mission1.json
  ${PROJECT_SOURCE_DIR}/missions/paper_mission2.json
  ${PROJECT_SOURCE_DIR}/missions/paper_mission3.json
  ${PROJECT_SOURCE_DIR}/missions/example_waypoints.json
  ${PROJECT_SOURCE_DIR}/missions/example_ring_figure8.json
)
list(TRANSFORM SWARM_WEB_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ REGEX "^[^/]")

set(SWARM_WEB_DIST ${CMAKE_CURRENT_SOURCE_DIR}/dist CACHE INTERNAL "Built browser UI (swarm_server --web-dir)")
set(stamp ${CMAKE_CURRENT_BINARY_DIR}/web_ui.stamp)

if(NOT SWARM_NPM_EXECUTABLE OR NOT SWARM_NODE_EXECUTABLE)
  message(STATUS "web: npm/node not found: the browser UI (web/dist) is not built and the browser "
                 "tests are skipped. Install Node.js 18.19+ and npm (scripts/setup.sh installs Debian's) "
                 "and configure again (docs/ui.md).")
  # Still offer the target, so `cmake --build . -t web_ui` explains itself.
  add_custom_target(web_ui
    COMMAND ${CMAKE_COMMAND} -E echo "web_ui: npm not found; install Node.js 18.19+ and npm: scripts/setup.sh (docs/ui.md)"
    COMMAND ${CMAKE_COMMAND} -E false)
  return()
endif()

add_custom_command(
  OUTPUT ${stamp}
  COMMAND ${CMAKE_COMMAND} -DNPM=${SWARM_NPM_EXECUTABLE} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}
          -DSTAMP=${stamp} -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_ui.cmake
  DEPENDS ${SWARM_WEB_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_ui.cmake
  COMMENT "web: building the browser UI into web/dist (npm ci if needed, npm run build)"
  VERBATIM)
add_custom_target(web_ui ALL DEPENDS ${stamp})

# Unit tests of the UI's pure logic (vitest): preset geometry, trajectory sampling, SSE
# parsing, error-path mapping. Label unit, like the C++ unit tests. The trajectories are also
# compared with core's own samples, written by the fixture trajectory_samples (ctest
# web_trajectory_samples, tests/web.cmake) to the file named here.
if(SWARM_BUILD_TESTS)
  add_test(NAME web_unit
    COMMAND ${SWARM_NPM_EXECUTABLE} run --silent test
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(web_unit PROPERTIES LABELS unit TIMEOUT 300 FIXTURES_REQUIRED trajectory_samples
    ENVIRONMENT "SWARM_TRAJECTORY_SAMPLES=${PROJECT_BINARY_DIR}/tests/trajectory_samples.json")
endif()
