# DDS agent benchmarks (docs/benchmarks.md "DDS agents"); included by bench/CMakeLists.txt.
# They start swarm_agent/swarm_ctl processes from the build tree, like the integration tests.
foreach(b dds_latency dds_scale)
  add_executable(swarm_bench_${b} ${CMAKE_CURRENT_LIST_DIR}/${b}.cpp)
  target_link_libraries(swarm_bench_${b} PRIVATE swarm::dds swarm::agent_record CLI11::CLI11 nlohmann_json::nlohmann_json
                                                 swarm::warnings)
  target_compile_definitions(swarm_bench_${b} PRIVATE
    SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(swarm_bench_${b} swarm_agent swarm_ctl)
endforeach()

# Lockstep at scale compares with the in-process simulator.
add_executable(swarm_bench_dds_lockstep ${CMAKE_CURRENT_LIST_DIR}/dds_lockstep.cpp)
target_link_libraries(swarm_bench_dds_lockstep PRIVATE swarm::dds swarm::agent_record swarm::simlib CLI11::CLI11
                                                        nlohmann_json::nlohmann_json swarm::warnings)
target_compile_definitions(swarm_bench_dds_lockstep PRIVATE
  SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(swarm_bench_dds_lockstep swarm_agent swarm_ctl)

# The neighbour exchange's two designs, on the benchmark's own topics.
add_executable(swarm_bench_dds_neighbors ${CMAKE_CURRENT_LIST_DIR}/dds_neighbors.cpp)
target_link_libraries(swarm_bench_dds_neighbors PRIVATE swarm::dds CLI11::CLI11
                                                         nlohmann_json::nlohmann_json swarm::warnings)

# The benchmarks start agents as processes; none links the agent runner.
foreach(b dds_latency dds_scale dds_lockstep dds_neighbors)
  swarm_check_link_closure(swarm_bench_${b} "swarm_agent_lib|swarm::agent$")
endforeach()
