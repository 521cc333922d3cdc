# swarm::idl: the DDS wire types, generated from swarm.idl by fastddsgen at build time into
# the build tree (never committed). Generated code is compiled without the project's strict
# warnings; its headers are SYSTEM includes for the same reason.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(_idl ${CMAKE_CURRENT_SOURCE_DIR}/swarm.idl)
set(_gen_root ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_gen_dir ${_gen_root}/swarm/idl)
set(_gen_src ${_gen_dir}/swarm.cxx ${_gen_dir}/swarmPubSubTypes.cxx)
set(_gen_hdr ${_gen_dir}/swarm.h ${_gen_dir}/swarmPubSubTypes.h)

add_custom_command(
  OUTPUT ${_gen_src} ${_gen_hdr}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen_dir}
  COMMAND ${FASTDDSGEN} -replace -d ${_gen_dir} ${_idl}
  DEPENDS ${_idl}
  COMMENT "fastddsgen: generating DDS types from swarm.idl"
  VERBATIM)

add_library(swarm_idl STATIC ${_gen_src} ${_gen_hdr})
add_library(swarm::idl ALIAS swarm_idl)
target_include_directories(swarm_idl SYSTEM PUBLIC ${_gen_root})
target_link_libraries(swarm_idl PUBLIC fastrtps fastcdr)
set_target_properties(swarm_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
