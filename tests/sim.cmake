# In-process simulator: mission targets (closed_loop), determinism (regression), CLI.
swarm_add_gtest(test_sim_missions LABEL closed_loop
  SOURCES sim/test_missions.cpp sim/test_formation_frame_sim.cpp sim/test_formation_change_sim.cpp
  LIBS swarm::simlib)
# The safety filter in closed loop (docs/MATH.md §11): crossings, a permutation, the geofence.
swarm_add_gtest(test_sim_avoidance LABEL closed_loop
  SOURCES sim/test_avoidance_sim.cpp
  LIBS swarm::simlib)
# 200 quadrotors (missions/grid_200.json), about 7 s.
swarm_add_gtest(test_sim_large LABEL closed_loop
  SOURCES sim/test_large_formation_sim.cpp
  LIBS swarm::simlib)
swarm_add_gtest(test_sim_regression LABEL regression
  SOURCES sim/test_determinism.cpp sim/test_cli.cpp
  LIBS swarm::simlib)
add_dependencies(test_sim_regression swarm_sim)

# The layer rule at test time too: no forbidden header is included anywhere under core/.
add_test(NAME core_has_no_io_headers
  COMMAND ${CMAKE_COMMAND} -DDIR=${PROJECT_SOURCE_DIR}/core -P ${PROJECT_SOURCE_DIR}/cmake/CheckCoreHeaders.cmake)
set_tests_properties(core_has_no_io_headers PROPERTIES LABELS unit)
