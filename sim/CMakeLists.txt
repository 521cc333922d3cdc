# swarm::simlib: the in-process swarm (core + in-memory bus + result files).
add_library(swarm_sim_lib STATIC
  src/bus.cpp
  src/simulation.cpp
  src/svg.cpp
  src/plot_figure.cpp
  src/plots.cpp
  src/plot_3d.cpp
  src/telemetry_csv.cpp
  src/flightlog_adapter.cpp
  src/experiments.cpp
)
add_library(swarm::simlib ALIAS swarm_sim_lib)
target_include_directories(swarm_sim_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_sim_lib PUBLIC swarm::core swarm::flightlog PRIVATE swarm::util swarm::warnings)

add_executable(swarm_sim src/main.cpp src/progress.cpp)
target_link_libraries(swarm_sim PRIVATE swarm::simlib swarm::util CLI11::CLI11 swarm::warnings)
