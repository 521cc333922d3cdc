# scripts/demo.sh as a user runs it (tests/demo/test_demo.sh: bad flags, the mission cycle,
# agent hosts), on DDS domain 131. Label integration: scripts/test.sh runs it in its serial pass.
if(TARGET swarm_server AND TARGET swarm_agent)
  add_test(NAME demo_cycle COMMAND ${PROJECT_SOURCE_DIR}/tests/demo/test_demo.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(demo_cycle PROPERTIES LABELS integration TIMEOUT 300 RESOURCE_GROUPS cpu:${SWARM_COST_HEAVY})
endif()
