# cmake --install into a temporary prefix, then the installed server serves the installed UI.
if(TARGET swarm_server)
  add_test(NAME install_layout COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(install_layout PROPERTIES LABELS unit TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
