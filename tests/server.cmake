# Mission server tests (tests/server/): registry, hub, metrics and replay logic (unit), and a
# real swarm_server process on a free loopback port with real swarm_agent processes
# (integration). Each test runs on its own DDS domain in 100-229, chosen by the build
# directory and skipped if other participants are heard there (server_harness.hpp
# TestDomain), so parallel runs, also of other build trees, do not collide with each other
# or with the agent tests' 50-69.
if(TARGET swarm::server)
  find_package(SQLite3 REQUIRED)
  swarm_add_gtest(test_server_unit LABEL unit
    SOURCES server/test_registry.cpp server/test_hub.cpp server/test_metrics.cpp server/test_replay.cpp
            server/test_service.cpp server/test_avoidance_watch.cpp
    LIBS swarm::server swarm::simlib SQLite::SQLite3)

  swarm_add_gtest(test_server_api LABEL integration TIMEOUT 300 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_api.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_api swarm_server swarm_agent)

  swarm_add_gtest(test_server_missions LABEL integration TIMEOUT 600 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_missions.cpp
    LIBS swarm::server_http swarm::simlib)
  add_dependencies(test_server_missions swarm_server swarm_agent)
  # The MCAP export is also read with @mcap/core and protobufjs (tests/mcap/check_mcap.mjs).
  find_program(SWARM_NODE_FOR_MCAP node)
  if(SWARM_NODE_FOR_MCAP)
    target_compile_definitions(test_server_missions PRIVATE SWARM_NODE_FOR_MCAP="${SWARM_NODE_FOR_MCAP}")
  endif()

  # Formation changes in flight (mission revisions) with real agents.
  swarm_add_gtest(test_server_revisions LABEL integration TIMEOUT 300 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_revisions.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_revisions swarm_server swarm_agent)

  swarm_add_gtest(test_server_recovery LABEL integration TIMEOUT 400 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_recovery.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_recovery swarm_server swarm_agent)

  swarm_add_gtest(test_server_sse LABEL integration TIMEOUT 400
    SOURCES server/test_sse.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_sse swarm_server swarm_agent)

  # The separation monitor over real DDS: fake agents written from the test (server/test_separation.cpp).
  swarm_add_gtest(test_server_separation LABEL integration TIMEOUT 180 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_separation.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_separation swarm_server)

  # Collision avoidance through the server: 25 agents in two hosts, a crossing change over REST.
  swarm_add_gtest(test_server_avoidance LABEL integration TIMEOUT 300 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_avoidance.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_avoidance swarm_server swarm_agent)

  # Retention (--retain-missions, --retain-bytes): kill -9 mid-prune, 410 of a pruned mission,
  # never a running or queued one. Its one agent test takes the DDS domain ctest allocates.
  swarm_add_gtest(test_server_retention LABEL integration TIMEOUT 180 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_retention.cpp
    LIBS swarm::server_http SQLite::SQLite3)
  add_dependencies(test_server_retention swarm_server swarm_agent)

  # HTTPS (--tls-cert/--tls-key) with a throwaway self-signed certificate (openssl command).
  swarm_add_gtest(test_server_tls LABEL integration TIMEOUT 120 COST ${SWARM_COST_LIGHT} DDS_DOMAIN
    SOURCES server/test_tls.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_tls swarm_server)

  # The data directory on a full or read-only filesystem: a tmpfs mounted in the test's own
  # mount namespace (needs root; exit code 77 = skipped otherwise). One ctest entry running
  # both cases; its own main() makes the namespace before any thread starts.
  add_executable(test_server_storage_faults server/test_storage_faults.cpp)
  target_link_libraries(test_server_storage_faults PRIVATE swarm::server_http SQLite::SQLite3 GTest::gtest
                                                           swarm::warnings)
  target_compile_definitions(test_server_storage_faults PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(test_server_storage_faults swarm_server swarm_agent)
  add_test(NAME ServerStorageFaults COMMAND test_server_storage_faults)
  set_tests_properties(ServerStorageFaults PROPERTIES LABELS "faults;integration" TIMEOUT 400
                                                      SKIP_RETURN_CODE 77
                                                      RESOURCE_GROUPS "cpu:${SWARM_COST_LIGHT},dds_domain:1")
endif()

# Black-box HTTP fuzz of a live swarm_server (fuzz/http_fuzz.cpp; docs/reliability.md "Bad
# input"): random and mutated requests for a bounded time, no 5xx, alive, /health OK, RSS
# bounded. Once without DDS, once with DDS on (no agents) on domain 17.
if(TARGET swarm_server)
  add_executable(swarm_http_fuzz ${PROJECT_SOURCE_DIR}/fuzz/http_fuzz.cpp)
  target_link_libraries(swarm_http_fuzz PRIVATE swarm::warnings)
  add_dependencies(swarm_http_fuzz swarm_server)
  foreach(run no_dds dds)
    if(run STREQUAL "dds")
      set(_mode --domain 17 --seed 2)
    else()
      set(_mode --no-dds --seed 1)
    endif()
    add_test(NAME http_fuzz_${run}
             COMMAND swarm_http_fuzz --server $<TARGET_FILE:swarm_server>
                     --missions ${PROJECT_SOURCE_DIR}/missions
                     --work ${PROJECT_BINARY_DIR}/test-server-runs/http_fuzz_${run}
                     --seconds 30 ${_mode})
    set_tests_properties(http_fuzz_${run} PROPERTIES LABELS faults TIMEOUT 120)
  endforeach()
endif()
