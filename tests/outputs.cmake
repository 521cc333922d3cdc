# Flight-log codec and sim result files (included from tests/CMakeLists.txt).
swarm_add_gtest(test_flightlog LABEL unit
  SOURCES flightlog/test_flightlog.cpp
  LIBS swarm::flightlog swarm::test_support)
if(TARGET swarm::simlib)
  swarm_add_gtest(test_outputs LABEL unit
    SOURCES sim/test_outputs.cpp
    LIBS swarm::simlib swarm::flightlog swarm::test_support)
endif()
