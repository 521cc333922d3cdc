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
            server/test_service.cpp
    LIBS swarm::server swarm::simlib SQLite::SQLite3)

  swarm_add_gtest(test_server_api LABEL integration TIMEOUT 300
    SOURCES server/test_api.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_api swarm_server swarm_agent)

  swarm_add_gtest(test_server_missions LABEL integration TIMEOUT 600
    SOURCES server/test_missions.cpp
    LIBS swarm::server_http swarm::simlib)
  add_dependencies(test_server_missions swarm_server swarm_agent)

  swarm_add_gtest(test_server_recovery LABEL integration TIMEOUT 400
    SOURCES server/test_recovery.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_recovery swarm_server swarm_agent)

  swarm_add_gtest(test_server_sse LABEL integration TIMEOUT 400
    SOURCES server/test_sse.cpp
    LIBS swarm::server_http)
  add_dependencies(test_server_sse swarm_server swarm_agent)
endif()
