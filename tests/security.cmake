# DDS Security tests (tests/security/; docs/security.md): ctest labels integration and
# security, DDS domains 80-89. The PKI (scripts/make_pki.sh) is made once per ctest run by a
# fixture in the build tree and removed by its cleanup.
if(TARGET swarm::dds AND TARGET swarm::simlib AND TARGET swarm::server_http)
  set(SWARM_SECURITY_PKI_DIR ${PROJECT_BINARY_DIR}/test-security-pki)
  add_executable(test_security security/test_security.cpp security/test_security_hosts.cpp)
  target_link_libraries(test_security PRIVATE swarm::dds swarm::agent_record swarm::simlib swarm::server_http GTest::gtest GTest::gtest_main swarm::warnings)
  target_compile_definitions(test_security PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}"
    SWARM_SECURITY_PKI_DIR="${SWARM_SECURITY_PKI_DIR}")
  add_dependencies(test_security swarm_agent swarm_ctl swarm_server)

  add_test(NAME SecurityPki.Create
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/make_pki.sh ${SWARM_SECURITY_PKI_DIR} --agents 0-4 --host host0=0-1 --extra-ca)
  add_test(NAME SecurityPki.Remove COMMAND ${CMAKE_COMMAND} -E rm -rf ${SWARM_SECURITY_PKI_DIR})
  set_tests_properties(SecurityPki.Create PROPERTIES FIXTURES_SETUP security_pki LABELS "integration;security"
                                                     TIMEOUT 300 RESOURCE_GROUPS cpu:${SWARM_COST_LIGHT})
  set_tests_properties(SecurityPki.Remove PROPERTIES FIXTURES_CLEANUP security_pki LABELS "integration;security"
                                                     RESOURCE_GROUPS cpu:1)
  # Two labels: gtest_discover_tests flattens a list given in PROPERTIES, so they are set by
  # an include file that ctest runs after the discovered tests are added.
  gtest_discover_tests(test_security
    PROPERTIES TIMEOUT 240 FIXTURES_REQUIRED security_pki RESOURCE_GROUPS cpu:${SWARM_COST_LIGHT}
    TEST_LIST swarm_security_tests DISCOVERY_TIMEOUT 60)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/security_labels.cmake
       "set_tests_properties(\${swarm_security_tests} PROPERTIES LABELS \"integration;security\")\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/security_labels.cmake)
endif()
