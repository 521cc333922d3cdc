# Several hosts in Linux network namespaces (needs root and iproute2; skipped otherwise).
if(TARGET swarm_server AND TARGET swarm_agent)
  add_test(NAME multihost_namespaces
           COMMAND ${PROJECT_SOURCE_DIR}/tests/multihost/test_multihost.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(multihost_namespaces PROPERTIES LABELS integration TIMEOUT 400
                       RESOURCE_GROUPS cpu:${SWARM_COST_HEAVY} SKIP_RETURN_CODE 77)
endif()
