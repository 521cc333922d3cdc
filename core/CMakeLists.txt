# swarm::core: the DDS-free flight math. Eigen and nlohmann-json only; no I/O (ARCHITECTURE.md).
add_library(swarm_core STATIC
  src/types.cpp
  src/rng.cpp
  src/plant.cpp
  src/mixer.cpp
  src/command_filter.cpp
  src/controller.cpp
  src/trajectory.cpp
  src/mission.cpp
  src/mission_format.cpp
  src/mission_json_reader.cpp
  src/mission_sections.cpp
  src/mission_parse.cpp
  src/mission_text_parser.cpp
  src/mission_to_json.cpp
  src/mission_events.cpp
  src/mission_revision.cpp
  src/formation_change.cpp
  src/formation.cpp
  src/mission_frame.cpp
  src/formation_presets.cpp
  src/spatial_hash.cpp
  src/leader_estimator.cpp
  src/clock_offset.cpp
  src/safety_filter.cpp
  src/leader_supervisor.cpp
  src/agent_core.cpp
  src/metrics.cpp
  src/separation.cpp
  src/separation_monitor.cpp
  src/utf8.cpp
)
add_library(swarm::core ALIAS swarm_core)
target_include_directories(swarm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                                 PRIVATE swarm::warnings)

# The layer rule, enforced at configure time: nothing with I/O in core's link closure.
include(SwarmLayerCheck)
swarm_check_link_closure(swarm_core "fastrtps|fastcdr|fastdds|httplib|protobuf|sqlite|ssl|Threads")
