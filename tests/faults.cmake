# Fault tests (label `faults`; issue "Fault tolerance and security"). The multi-process ones
# also carry `integration`, so scripts/test.sh runs them in its serial pass.
#   test_kill_matrix: kill -9 of a follower, the leader and the server in each mission phase
#                     (DDS domains 30-38, one per case), of an agent host (39), and of a
#                     follower then the leader while it is down (41).
#   netimpair_*:      loss, delay with jitter and a healing partition in network namespaces,
#                     through swarm_netimpair (a user-space switch: this kernel has no sch_netem).
add_executable(swarm_netimpair netimpair/netimpair.cpp)
target_link_libraries(swarm_netimpair PRIVATE swarm::warnings)

if(TARGET swarm::dds)
  # Formation error of a follower from the agents' CSV records (for the shell tests).
  add_executable(swarm_formation_error faults/formation_error.cpp)
  target_link_libraries(swarm_formation_error PRIVATE swarm::dds swarm::agent_record swarm::warnings)
  target_compile_definitions(swarm_formation_error PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
endif()

if(TARGET swarm::server_http AND TARGET swarm::dds)
  add_executable(test_kill_matrix faults/test_kill_matrix.cpp)
  target_link_libraries(test_kill_matrix PRIVATE swarm::server_http swarm::dds swarm::agent_record GTest::gtest GTest::gtest_main
                                                 swarm::warnings)
  target_compile_definitions(test_kill_matrix PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(test_kill_matrix swarm_server swarm_agent)
  # One ctest entry per case (gtest_discover_tests cannot give a test two labels).
  foreach(victim Follower Leader Server)
    foreach(phase BeforeStart Converging Steady)
      set(case ${victim}Killed${phase})
      add_test(NAME KillMatrix.${case}
               COMMAND test_kill_matrix --gtest_filter=Faults/KillMatrix.SurvivorsCopeAndTheVictimRejoins/${case})
      set_tests_properties(KillMatrix.${case} PROPERTIES LABELS "integration;faults" TIMEOUT 150
                                              RESOURCE_GROUPS cpu:${SWARM_COST_ALONE} RESOURCE_LOCK fastdds_shm)
    endforeach()
  endforeach()
  # The agent-host row: a host of the leader and follower 1, killed steady; and the rejoin
  # row: follower 2 killed, the leader killed while it is down, follower 2 restarted.
  foreach(case HostKilledSteady FollowerThenLeaderKilledSteady)
    add_test(NAME KillMatrix.${case}
             COMMAND test_kill_matrix --gtest_filter=Faults/KillMatrix.SurvivorsCopeAndTheVictimRejoins/${case})
    set_tests_properties(KillMatrix.${case} PROPERTIES LABELS "integration;faults" TIMEOUT 150
                                                RESOURCE_GROUPS cpu:${SWARM_COST_ALONE} RESOURCE_LOCK fastdds_shm)
  endforeach()
endif()

# Clock offsets (docs/agents.md "Clocks"): agents under libfaketime (Debian package faketime;
# skipped without it), the server and its DDS domain from ctest's dds_domain resource. Alone:
# it compares formation RMS figures within 10 mm of a reference flight of its own.
if(TARGET swarm::server_http AND TARGET swarm::dds)
  add_executable(test_clock_offsets faults/test_clock_offsets.cpp)
  target_link_libraries(test_clock_offsets PRIVATE swarm::server_http swarm::dds swarm::agent_record GTest::gtest
                                                   GTest::gtest_main swarm::warnings)
  target_compile_definitions(test_clock_offsets PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(test_clock_offsets swarm_server swarm_agent)
  add_test(NAME ClockOffsets.AgentsFlyOnTheIssuersTimeAndRefuseWhatTheyCannotPlace
           COMMAND test_clock_offsets --gtest_filter=ClockOffsets.AgentsFlyOnTheIssuersTimeAndRefuseWhatTheyCannotPlace)
  set_tests_properties(ClockOffsets.AgentsFlyOnTheIssuersTimeAndRefuseWhatTheyCannotPlace PROPERTIES
                       LABELS "integration;faults" TIMEOUT 400
                       RESOURCE_GROUPS "cpu:${SWARM_COST_ALONE},dds_domain:1")
endif()

# Network impairment in namespaces (root, iproute2 and ethtool; skipped otherwise). The bound
# is the follower's max formation error over t = 10..19.5 s (measured values and why the
# delay scenario needs a longer deadline: docs/reliability.md "Faults"). loss30 also bounds
# every agent's worst loop iteration at 2 publish periods (FAULTS_LOOP_PERIODS), and gives the
# mission a 12 s start delay (FAULTS_START_DELAY_S): endpoint discovery under 30 % loss can
# take longer than the default 5 s (docs/reliability.md "Faults").
if(TARGET swarm_server AND TARGET swarm_agent AND TARGET swarm_formation_error)
  set(netimpair_env_loss10 "FAULTS_BOUND_MM=60")
  set(netimpair_env_loss30 "FAULTS_BOUND_MM=100;FAULTS_LOOP_PERIODS=2;FAULTS_START_DELAY_S=12")
  set(netimpair_env_delay20 "FAULTS_BOUND_MM=60;SWARM_FAULTS_AGENT_ARGS=--deadline-periods 6")
  set(netimpair_env_partition "FAULTS_BOUND_MM=60")
  foreach(scenario loss10 loss30 delay20 partition)
    add_test(NAME netimpair_${scenario}
             COMMAND ${PROJECT_SOURCE_DIR}/tests/faults/test_netimpair.sh ${PROJECT_BINARY_DIR} ${scenario})
    set_tests_properties(netimpair_${scenario} PROPERTIES LABELS "integration;faults" TIMEOUT 240
                         RESOURCE_GROUPS cpu:${SWARM_COST_ALONE} SKIP_RETURN_CODE 77
                         ENVIRONMENT "${netimpair_env_${scenario}}")
  endforeach()
endif()
