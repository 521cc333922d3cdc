# Mission server benchmark (docs/benchmarks.md "Mission server"); included by bench/CMakeLists.txt.
# Each starts swarm_server and swarm_agent processes from the build tree through the server test
# harness (tests/server/server_harness.hpp), like the integration tests.
function(swarm_add_server_bench name source)
  add_executable(${name} ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
  target_link_libraries(${name} PRIVATE swarm::server_http CLI11::CLI11 nlohmann_json::nlohmann_json swarm::warnings)
  target_compile_definitions(${name} PRIVATE SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(${name} swarm_server swarm_agent)
endfunction()

# SSE fan-out: N clients of the live or a mission stream, publish-to-client latency.
swarm_add_server_bench(swarm_bench_server_sse server_sse.cpp)

# Load: SSE clients + mission submissions at a fixed rate + live agents; server RSS over time.
swarm_add_server_bench(swarm_bench_server_load server_load.cpp)

# Ingest: N agents in hosts flying a grid mission submitted over REST, SSE clients on it;
# states published against states in the flight log.
swarm_add_server_bench(swarm_bench_server_ingest server_ingest.cpp)

# Soak (issue 32): missions cycled for an hour with host kills and a server restart; server and
# host RSS, fds, threads and the data directory's size sampled (docs/reliability.md "Soak").
swarm_add_server_bench(swarm_bench_soak soak.cpp)
