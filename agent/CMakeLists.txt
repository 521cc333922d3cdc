# agent/: one agent process over Fast DDS (ARCHITECTURE.md "DDS"; docs/agents.md).
#   swarm::dds   participant, topics, QoS, IDL<->core conversions, the agent runner
#   swarm_agent  one quadrotor, or a host of many           swarm_ctl  mission / command / clock / watch
find_package(fastrtps REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)  # DDS Security file checks (participant.cpp); Fast DDS links it too

add_library(swarm_dds STATIC
  src/convert.cpp
  src/qos.cpp
  src/participant.cpp
  src/record.cpp
  src/agent_runner.cpp
  src/agent_endpoints.cpp
  src/agent_leader_readers.cpp
  src/agent_inbox.cpp
  src/agent_realtime.cpp
  src/agent_lockstep.cpp
  src/agent_publish.cpp
  src/state_publisher.cpp
  src/id_list.cpp
)
add_library(swarm::dds ALIAS swarm_dds)
target_include_directories(swarm_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_dds PUBLIC swarm::core swarm::idl swarm::flightlog fastrtps spdlog::spdlog Threads::Threads
                                PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto swarm::warnings)
target_compile_definitions(swarm_dds PRIVATE SWARM_VERSION="${PROJECT_VERSION}")

add_executable(swarm_agent src/main.cpp)
target_link_libraries(swarm_agent PRIVATE swarm::dds CLI11::CLI11 swarm::warnings)

add_executable(swarm_ctl tools/ctl.cpp)
target_link_libraries(swarm_ctl PRIVATE swarm::dds CLI11::CLI11 nlohmann_json::nlohmann_json swarm::warnings)

# Profiles next to the binaries, so that tests and the launcher find them in the build tree.
foreach(p default.xml udp_only.xml discovery_client.xml)
  configure_file(profiles/${p} ${CMAKE_CURRENT_BINARY_DIR}/profiles/${p} COPYONLY)
endforeach()

install(TARGETS swarm_agent swarm_ctl RUNTIME DESTINATION bin)
install(FILES profiles/default.xml profiles/udp_only.xml profiles/discovery_client.xml
        DESTINATION share/swarm/profiles)
