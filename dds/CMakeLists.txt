# dds/: the DDS layer every process shares (ARCHITECTURE.md "DDS"; docs/agents.md).
#   swarm::dds   participant, endpoints, QoS, IDL<->core conversions, health and its JSON,
#                the wall clock, the shared CLI flags, the DDS Security file checks, the
#                clock offset exchange with a mission's issuer (timesync), the ROS 2 messages
#                of the agents' states (ros2)
# The agent (agent/), the server (mission_server/), the tools, benchmarks and fuzzers link it;
# none of it knows the agent runner.
find_package(fastrtps REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)  # DDS Security file checks (security.cpp); Fast DDS links it too

add_library(swarm_dds STATIC
  src/convert.cpp
  src/qos.cpp
  src/ros2.cpp
  src/participant.cpp
  src/security.cpp
  src/timesync.cpp
)
add_library(swarm::dds ALIAS swarm_dds)
target_include_directories(swarm_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_dds PUBLIC swarm::core swarm::idl swarm::idl_ros2 fastrtps spdlog::spdlog Threads::Threads
                                PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto swarm::warnings)

# Profiles next to the binaries, so that tests and the launcher find them in the build tree.
foreach(p default.xml udp_only.xml discovery_client.xml discovery_server.xml)
  configure_file(profiles/${p} ${CMAKE_CURRENT_BINARY_DIR}/profiles/${p} COPYONLY)
endforeach()
