# util/: small helpers with I/O that several programs share and core may not have
# (ARCHITECTURE.md "Layers"):
#   swarm::util  atomic file replacement, the process's CPU time, the project's version, a
#                fixed-memory histogram for percentiles of long streams (log_histogram)
add_library(swarm_util STATIC src/atomic_file.cpp src/log_histogram.cpp src/process.cpp)
add_library(swarm::util ALIAS swarm_util)
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/gen/swarm/util/version.hpp @ONLY)
target_include_directories(swarm_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_link_libraries(swarm_util PRIVATE swarm::warnings)
