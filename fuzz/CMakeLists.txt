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

# The MCAP export and writer, fed fuzzed flight logs (seed corpus fuzz/corpus/mcap).
swarm_add_fuzzer(fuzz_mcap fuzz_mcap.cpp)
target_link_libraries(fuzz_mcap PRIVATE swarm::flightlog swarm::warnings)

# The IDL <-> core conversions of swarm::dds (dds/src/convert.cpp), and the generated types.
# swarm::dds is instrumented like every library of a sanitized build (swarm::warnings); the
# generated (de)serializers of swarm::idl are instrumented here too, for ASan and for
# libFuzzer's coverage feedback. No agent code is linked.
if(TARGET swarm::dds)
  swarm_add_fuzzer(fuzz_convert fuzz_convert.cpp)
  target_link_libraries(fuzz_convert PRIVATE swarm::dds nlohmann_json::nlohmann_json swarm::warnings)
  if(SWARM_SANITIZE)
    target_compile_options(swarm_idl PRIVATE -fsanitize=${SWARM_SANITIZE} -fno-omit-frame-pointer)
  endif()
  swarm_check_link_closure(fuzz_convert "swarm_agent|swarm::agent")
endif()
