# The OpenAPI description (docs/openapi.json; docs/api.md "OpenAPI"), label integration:
# tests/server/test_openapi.mjs against a real swarm_server on a free loopback port with one
# real swarm_agent on DDS domain 231 (outside the server tests' 100-229 and the agent tests'
# 50-69). The route table and the documented operations in both directions, every
# operation requested (success and client error) and every response validated against its
# documented schema with ajv, the document with @seriousme/openapi-schema-validator (both
# from web/node_modules; tests/browser/harness.mjs starts and stops the processes).
find_program(SWARM_NODE_FOR_TESTS node)
if(NOT SWARM_NODE_FOR_TESTS OR NOT TARGET web_ui OR NOT TARGET swarm_server OR NOT TARGET swarm_agent)
  message(STATUS "OpenAPI test: skipped (needs node, the web_ui target and swarm_server and swarm_agent)")
  return()
endif()

add_test(NAME server_openapi
  COMMAND ${SWARM_NODE_FOR_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/server/test_openapi.mjs
          --server $<TARGET_FILE:swarm_server>
          --agent $<TARGET_FILE:swarm_agent>
          --web-dir ${PROJECT_SOURCE_DIR}/web/dist
          --web-src ${PROJECT_SOURCE_DIR}/web
          --source ${PROJECT_SOURCE_DIR}
          --artifacts ${CMAKE_CURRENT_BINARY_DIR}/openapi
          --domain 231
          --timeout-s 150)
set_tests_properties(server_openapi PROPERTIES LABELS integration TIMEOUT 180 RESOURCE_GROUPS cpu:${SWARM_COST_LIGHT})
