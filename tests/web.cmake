# The UI's copy of core's trajectories (web/src/trajectory.ts) against core itself
# (docs/ui.md "Tests"): trajectory_samples samples every trajectory type in C++ into
# build/tests/trajectory_samples.json (ctest web_trajectory_samples, fixture
# trajectory_samples), which web_unit (web/CMakeLists.txt) requires and reads through
# SWARM_TRAJECTORY_SAMPLES (web/tests/unit/trajectory_core.test.ts). Also the missions the
# UI ships as presets (web/src/mission.ts).
add_executable(trajectory_samples web/trajectory_samples.cpp)
target_link_libraries(trajectory_samples PRIVATE swarm::core swarm::warnings)
add_test(NAME web_trajectory_samples
  COMMAND trajectory_samples ${CMAKE_CURRENT_BINARY_DIR}/trajectory_samples.json
          ${PROJECT_SOURCE_DIR}/missions/paper_mission1.json ${PROJECT_SOURCE_DIR}/missions/paper_mission2.json
          ${PROJECT_SOURCE_DIR}/missions/paper_mission3.json ${PROJECT_SOURCE_DIR}/missions/example_waypoints.json
          ${PROJECT_SOURCE_DIR}/missions/example_ring_figure8.json)
set_tests_properties(web_trajectory_samples PROPERTIES LABELS unit TIMEOUT 60 FIXTURES_SETUP trajectory_samples)
