find_package(GTest REQUIRED)
include(GoogleTest)

# swarm_add_gtest(NAME LABEL label SOURCES ... LIBS ...)
function(swarm_add_gtest name)
  cmake_parse_arguments(T "" "LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main swarm::warnings)
  target_compile_definitions(${name} PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT ${T_TIMEOUT}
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
          core/test_separation_monitor.cpp
  LIBS swarm::core)
swarm_add_gtest(test_mission LABEL unit
  SOURCES core/test_mission.cpp core/test_mission_invalid.cpp core/test_mission_frame.cpp core/test_trajectory.cpp
          core/test_mission_events.cpp core/test_mission_revision.cpp
  LIBS swarm::core swarm::test_support)
swarm_add_gtest(test_mission_presets LABEL unit
  SOURCES core/test_mission_presets.cpp
  LIBS swarm::core swarm::test_support)

# Test groups owned by other parts of the tree.
foreach(group outputs mcap sim agent server openapi browser docker multihost install security faults containers demo)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${group}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${group}.cmake)
  endif()
endforeach()
