# Mission server benchmark (docs/benchmarks.md "Mission server"); included by bench/CMakeLists.txt.
# Starts swarm_server and swarm_agent processes from the build tree, like the integration tests.
add_executable(swarm_bench_server_sse ${CMAKE_CURRENT_LIST_DIR}/server_sse.cpp)
target_include_directories(swarm_bench_server_sse PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
target_link_libraries(swarm_bench_server_sse PRIVATE swarm::server_http CLI11::CLI11 nlohmann_json::nlohmann_json
                                                     swarm::warnings)
target_compile_definitions(swarm_bench_server_sse PRIVATE
  SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(swarm_bench_server_sse swarm_server swarm_agent)

# Load: SSE clients + mission submissions at a fixed rate + live agents; server RSS over time.
add_executable(swarm_bench_server_load ${CMAKE_CURRENT_LIST_DIR}/server_load.cpp)
target_include_directories(swarm_bench_server_load PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
target_link_libraries(swarm_bench_server_load PRIVATE swarm::server_http CLI11::CLI11 nlohmann_json::nlohmann_json
                                                      swarm::warnings)
target_compile_definitions(swarm_bench_server_load PRIVATE
  SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(swarm_bench_server_load swarm_server swarm_agent)
