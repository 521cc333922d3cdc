# swarm_fastddsgen_library(TARGET IDL GEN_SUBDIR): a static library of the types fastddsgen
# generates from IDL at build time into the build tree (never committed), included as
# <GEN_SUBDIR>/<name>.h. Generated code is compiled without the project's strict warnings; its
# headers are SYSTEM includes for the same reason.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

function(swarm_fastddsgen_library target idl gen_subdir)
  get_filename_component(_name ${idl} NAME_WE)
  set(_gen_root ${CMAKE_CURRENT_BINARY_DIR}/gen)
  set(_gen_dir ${_gen_root}/${gen_subdir})
  set(_gen_src ${_gen_dir}/${_name}.cxx ${_gen_dir}/${_name}PubSubTypes.cxx)
  set(_gen_hdr ${_gen_dir}/${_name}.h ${_gen_dir}/${_name}PubSubTypes.h)
  add_custom_command(
    OUTPUT ${_gen_src} ${_gen_hdr}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen_dir}
    COMMAND ${FASTDDSGEN} -replace -d ${_gen_dir} ${idl}
    DEPENDS ${idl}
    COMMENT "fastddsgen: generating DDS types from ${_name}.idl"
    VERBATIM)
  add_library(${target} STATIC ${_gen_src} ${_gen_hdr})
  target_include_directories(${target} SYSTEM PUBLIC ${_gen_root})
  target_link_libraries(${target} PUBLIC fastrtps fastcdr)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
