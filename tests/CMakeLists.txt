# The test programs' own code at -O1 when asked (SWARM_TESTS_O1; top-level CMakeLists.txt):
# it only drives the libraries and programs under test, which keep their flags. Without the
# two flow warnings that give false positives at -O1 (cmake/SwarmWarnings.cmake).
if(SWARM_TESTS_O1 AND CMAKE_BUILD_TYPE MATCHES "^(RelWithDebInfo|Release)$")
  add_compile_options(-O1)
  set_property(DIRECTORY PROPERTY SWARM_O1_CODE ON)
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

# CPU costs. scripts/test.sh runs the multi-process tests (labels integration, browser) side
# by side as far as the machine has room: ctest's resource allocation with tests/resources.json,
# which gives this 2-core machine 10 "cpu" slots, a fifth of a core each. Every such test asks
# for the slots it may take at its busiest, with room for the jitter a real-time flight
# tolerates (docs/testing.md "CPU costs"):
#   light (3):  a few agent processes and a server, or a test process with fake agents (each
#               agent ~3 % of a core at 100 Hz): three fly at once
#   heavy (5):  Chromium rendering WebGL on the CPU (SwiftShader) beside its swarm, lockstep runs
#               (as fast as the CPU allows), the 50-client SSE load, the demo, the namespace hosts
#   alone (10): containers (image builds), fault tests that measure timing (kill -9 matrix,
#               network impairment): nothing else runs beside them
# Tests that ask for nothing (the unit tests of the first pass) are not limited by slots.
set(SWARM_COST_LIGHT 3)
set(SWARM_COST_HEAVY 5)
set(SWARM_COST_ALONE 10)

# swarm_add_gtest(NAME LABEL label [COST slots] [DDS_DOMAIN] [TIMEOUT s] SOURCES ... LIBS ...):
# a gtest binary whose cases are discovered as ctest tests; COST (multi-process tests: light,
# heavy or alone above) is given to every case. A binary whose cases differ has no COST: its
# cases get theirs in tests/test_costs.cmake.in. DDS_DOMAIN: each case also takes a DDS domain
# of its own from ctest (the resource dds_domain; tests/server/server_harness.hpp TestDomain).
function(swarm_add_gtest name)
  cmake_parse_arguments(T "DDS_DOMAIN" "LABEL;TIMEOUT;COST" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main swarm::warnings)
  target_compile_definitions(${name} PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set(_cost)
  if(T_COST AND T_DDS_DOMAIN)
    set(_cost RESOURCE_GROUPS "cpu:${T_COST},dds_domain:1")
  elseif(T_COST)
    set(_cost RESOURCE_GROUPS cpu:${T_COST})
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT} ${_cost}
                       DISCOVERY_TIMEOUT 60)
endfunction()

# swarm_test_support: the helpers under tests/common (header-only: child processes, announces, temp directories,
# a JSON Schema validator), for the tests and benchmarks that include them by name.
add_library(swarm_test_support INTERFACE)
add_library(swarm::test_support ALIAS swarm_test_support)
target_include_directories(swarm_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(swarm_test_support INTERFACE nlohmann_json::nlohmann_json)

swarm_add_gtest(test_core_unit LABEL unit
  SOURCES core/test_physics.cpp core/test_controllers.cpp core/test_formation.cpp core/test_formation_frame.cpp
          core/test_alloc.cpp core/test_agent_core.cpp core/test_leader_supervisor.cpp core/test_formation_change.cpp
          core/test_separation_monitor.cpp core/test_clock_offset.cpp
          core/test_safety_filter.cpp
  LIBS swarm::core)
swarm_add_gtest(test_mission LABEL unit
  SOURCES core/test_mission.cpp core/test_mission_invalid.cpp core/test_mission_frame.cpp core/test_trajectory.cpp
          core/test_mission_events.cpp core/test_mission_revision.cpp core/test_mission_schema_enums.cpp
  LIBS swarm::core swarm::test_support)
swarm_add_gtest(test_util LABEL unit
  SOURCES util/test_log_histogram.cpp
  LIBS swarm::util)
swarm_add_gtest(test_mission_presets LABEL unit
  SOURCES core/test_mission_presets.cpp
  LIBS swarm::core swarm::test_support)

# Test groups owned by other parts of the tree.
foreach(group outputs mcap sim agent server openapi browser docker multihost install security faults containers demo web)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${group}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${group}.cmake)
  endif()
endforeach()

# Costs of single discovered cases (ctest runs the file after the discovered tests are added).
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/test_costs.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/test_costs.cmake @ONLY)
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/test_costs.cmake)
