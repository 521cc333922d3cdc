# Agent tests (tests/agent/): IDL<->core conversions and the publish hand-off (unit) and multi-process DDS runs
# (integration; each test on its own DDS domain id, 50-69 and 72-78, so parallel runs cannot collide).
if(TARGET swarm::dds)
  swarm_add_gtest(test_agent_convert LABEL unit
    SOURCES agent/test_convert.cpp agent/test_ros2.cpp
    LIBS swarm::dds swarm::agent_record)
  # Two in-process participants on DDS domain 74: the clock offset exchange (docs/agents.md "Clocks").
  swarm_add_gtest(test_agent_timesync LABEL integration TIMEOUT 60 COST ${SWARM_COST_LIGHT}
    SOURCES agent/test_timesync.cpp
    LIBS swarm::dds)
  swarm_add_gtest(test_agent_publisher LABEL unit
    SOURCES agent/test_state_publisher.cpp agent/test_id_list.cpp
    LIBS swarm::agent)

  if(TARGET swarm::simlib)
    swarm_add_gtest(test_agent_integration LABEL integration TIMEOUT 240
      SOURCES agent/test_realtime.cpp agent/test_lockstep.cpp agent/test_faults.cpp
              agent/test_leader_kill_prediction.cpp agent/test_hosts.cpp agent/test_avoidance.cpp
      LIBS swarm::dds swarm::agent_record swarm::simlib)
    add_dependencies(test_agent_integration swarm_agent swarm_ctl)
    # One host with --ros2 on DDS domain 78, read with the ROS 2 types (docs/ros2.md).
    swarm_add_gtest(test_agent_ros2 LABEL integration TIMEOUT 120 COST ${SWARM_COST_LIGHT}
      SOURCES agent/test_ros2_topics.cpp
      LIBS swarm::dds swarm::agent_record swarm::simlib)
    add_dependencies(test_agent_ros2 swarm_agent swarm_ctl)
  endif()
endif()
