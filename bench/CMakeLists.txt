find_package(benchmark REQUIRED)

add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE swarm::simlib benchmark::benchmark swarm::warnings)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dds.cmake AND SWARM_BUILD_DDS)
  include(${CMAKE_CURRENT_SOURCE_DIR}/dds.cmake)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server.cmake AND SWARM_BUILD_DDS)
  include(${CMAKE_CURRENT_SOURCE_DIR}/server.cmake)
endif()
if(SWARM_BUILD_DDS)
  include(${CMAKE_CURRENT_SOURCE_DIR}/ui.cmake)
endif()
