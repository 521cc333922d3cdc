# swarm::idl: the DDS wire types, generated from swarm.idl by fastddsgen at build time
# (cmake/SwarmFastddsgen.cmake).
include(SwarmFastddsgen)
swarm_fastddsgen_library(swarm_idl ${CMAKE_CURRENT_SOURCE_DIR}/swarm.idl swarm/idl)
add_library(swarm::idl ALIAS swarm_idl)
