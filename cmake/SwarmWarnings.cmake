# Shared warnings target: every project target links swarm::warnings.
add_library(swarm_warnings INTERFACE)
add_library(swarm::warnings ALIAS swarm_warnings)
# SWARM_O1_CODE (a target property, or a directory property its targets inherit: tests/ with
# SWARM_TESTS_O1) leaves out two of GCC 12's flow warnings, which depend on the optimizer and
# give false positives at -O1 that -O2 does not show: "may be used uninitialized" of a copied
# std::optional<Eigen::Vector3d> and "potential null pointer dereference" of an indexed vector.
define_property(TARGET PROPERTY SWARM_O1_CODE INHERITED
                BRIEF_DOCS "compiled at -O1: without the optimizer-dependent flow warnings"
                FULL_DOCS "Set on tests/ when SWARM_TESTS_O1 is on (cmake/SwarmWarnings.cmake).")
set(_swarm_o1 "$<BOOL:$<TARGET_PROPERTY:SWARM_O1_CODE>>")
target_compile_options(swarm_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wdouble-promotion
  "$<$<NOT:${_swarm_o1}>:-Wnull-dereference>" "$<${_swarm_o1}:-Wno-maybe-uninitialized>")
if(SWARM_WERROR)
  target_compile_options(swarm_warnings INTERFACE -Werror)
endif()
if(SWARM_SANITIZE)
  target_compile_options(swarm_warnings INTERFACE -fsanitize=${SWARM_SANITIZE} -fno-omit-frame-pointer)
  target_link_options(swarm_warnings INTERFACE -fsanitize=${SWARM_SANITIZE})
endif()
