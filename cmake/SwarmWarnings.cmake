# Shared warnings target: every project target links swarm::warnings.
add_library(swarm_warnings INTERFACE)
add_library(swarm::warnings ALIAS swarm_warnings)
target_compile_options(swarm_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion)
if(SWARM_WERROR)
  target_compile_options(swarm_warnings INTERFACE -Werror)
endif()
if(SWARM_SANITIZE)
  target_compile_options(swarm_warnings INTERFACE -fsanitize=${SWARM_SANITIZE} -fno-omit-frame-pointer)
  target_link_options(swarm_warnings INTERFACE -fsanitize=${SWARM_SANITIZE})
endif()
