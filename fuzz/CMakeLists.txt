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

# The IDL <-> core conversions: convert.cpp and the generated types only (not the whole
# swarm::dds library, whose agent runner and participant code the harness never calls, so the
# sanitized build stays small). The generated (de)serializers are instrumented too, for ASan
# and for libFuzzer's coverage feedback.
if(TARGET swarm::idl)
  swarm_add_fuzzer(fuzz_convert fuzz_convert.cpp ${PROJECT_SOURCE_DIR}/agent/src/convert.cpp)
  target_include_directories(fuzz_convert PRIVATE ${PROJECT_SOURCE_DIR}/agent/include)
  target_link_libraries(fuzz_convert PRIVATE swarm::core swarm::idl nlohmann_json::nlohmann_json
                                             swarm::warnings)
  if(SWARM_SANITIZE)
    target_compile_options(swarm_idl PRIVATE -fsanitize=${SWARM_SANITIZE} -fno-omit-frame-pointer)
  endif()
endif()
