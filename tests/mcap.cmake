# MCAP export (tests/mcap/, docs/simulator.md "MCAP"): the writer record by record and the
# flight log as MCAP (gtest), and every MCAP swarm_sim writes read by readers we did not write
# (check_mcap.mjs: @mcap/core, protobufjs and @foxglove/schemas from web/node_modules; run
# scripts/setup_web.sh first). Without node the reader test is not registered.
swarm_add_gtest(test_mcap LABEL unit
  SOURCES mcap/test_mcap_records.cpp mcap/test_mcap_writer.cpp mcap/test_mcap_export.cpp
  LIBS swarm::flightlog)

find_program(SWARM_NODE_FOR_MCAP node)
if(NOT SWARM_NODE_FOR_MCAP OR NOT TARGET swarm_sim)
  message(STATUS "MCAP reader test: skipped (needs node and the swarm_sim target)")
  return()
endif()
add_test(NAME mcap_sim_readers
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mcap/test_sim_mcap.sh $<TARGET_FILE:swarm_sim> ${SWARM_NODE_FOR_MCAP}
          ${PROJECT_SOURCE_DIR}/web ${PROJECT_SOURCE_DIR}/missions/compose_v10.json)
set_tests_properties(mcap_sim_readers PROPERTIES LABELS unit TIMEOUT 120)
