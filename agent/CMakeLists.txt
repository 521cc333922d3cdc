# agent/: one agent process over DDS (ARCHITECTURE.md "DDS"; docs/agents.md).
#   swarm::agent_record  the CSV record of the samples an agent published (--record), read back
#                        by tests and benchmarks
#   swarm::agent         the agent runner (one agent or a host of many), its state publisher,
#                        id lists; over swarm::dds
#   swarm_agent  one quadrotor, or a host of many           swarm_ctl  mission / command / clock / watch
find_package(spdlog REQUIRED)

add_library(swarm_agent_record STATIC src/record.cpp)
add_library(swarm::agent_record ALIAS swarm_agent_record)
target_include_directories(swarm_agent_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_agent_record PUBLIC swarm::core swarm::flightlog PRIVATE swarm::warnings)

add_library(swarm_agent_lib STATIC
  src/agent_runner.cpp
  src/agent_endpoints.cpp
  src/agent_leader_readers.cpp
  src/agent_inbox.cpp
  src/agent_realtime.cpp
  src/agent_lockstep.cpp
  src/agent_publish.cpp
  src/agent_neighbors.cpp
  src/ros2_publisher.cpp
  src/state_publisher.cpp
  src/id_list.cpp
)
add_library(swarm::agent ALIAS swarm_agent_lib)
target_include_directories(swarm_agent_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_agent_lib PUBLIC swarm::dds swarm::agent_record swarm::core swarm::idl Threads::Threads
                                      PRIVATE swarm::util nlohmann_json::nlohmann_json spdlog::spdlog swarm::warnings)

add_executable(swarm_agent src/main.cpp)
target_link_libraries(swarm_agent PRIVATE swarm::agent swarm::util CLI11::CLI11 swarm::warnings)

add_executable(swarm_ctl tools/ctl.cpp)
target_link_libraries(swarm_ctl PRIVATE swarm::dds CLI11::CLI11 nlohmann_json::nlohmann_json swarm::warnings)
# swarm_ctl is a DDS tool, not an agent.
swarm_check_link_closure(swarm_ctl "swarm_agent")

install(TARGETS swarm_agent swarm_ctl RUNTIME DESTINATION bin)
