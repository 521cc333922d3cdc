add_subdirectory(flightlog)
if(SWARM_BUILD_DDS)
  add_subdirectory(dds)
endif()
