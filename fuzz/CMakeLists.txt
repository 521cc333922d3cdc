# libFuzzer harnesses (clang only): configure with
#   CC=clang CXX=clang++ cmake -DSWARM_FUZZ=ON -DSWARM_SANITIZE=address,undefined,fuzzer-no-link
# scripts/fuzz.sh does that and runs each harness for a bounded time on the seed corpus.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SWARM_FUZZ needs clang (libFuzzer); CMAKE_CXX_COMPILER_ID is ${CMAKE_CXX_COMPILER_ID}")
endif()

function(swarm_add_fuzzer name)
  add_executable(${name} ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

swarm_add_fuzzer(fuzz_mission fuzz_mission.cpp)
target_link_libraries(fuzz_mission PRIVATE swarm::core swarm::warnings)

swarm_add_fuzzer(fuzz_flightlog fuzz_flightlog.cpp)
target_link_libraries(fuzz_flightlog PRIVATE swarm::flightlog swarm::warnings)

if(TARGET swarm::dds AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_convert.cpp)
  swarm_add_fuzzer(fuzz_convert fuzz_convert.cpp)
  target_link_libraries(fuzz_convert PRIVATE swarm::dds swarm::warnings)
endif()
