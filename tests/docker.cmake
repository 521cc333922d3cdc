# Containers are validated, not run (no engine on these machines): compose files, the image's
# package lists against the set-up script and the binaries' shared libraries.
if(TARGET swarm_server AND TARGET swarm_agent)
  add_test(NAME docker_config COMMAND ${PROJECT_SOURCE_DIR}/docker/check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(docker_config PROPERTIES LABELS unit TIMEOUT 120)
endif()
