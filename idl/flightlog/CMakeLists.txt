# swarm::flightlog: the recordings. The protobuf flight-log codec (flightlog.proto), the CSV
# of agent samples (csv.hpp) that every CSV of samples uses, and the MCAP export (an MCAP
# writer, mcap_writer.hpp, and the flight log as MCAP with Foxglove's schemas,
# foxglove/foxglove.proto). The protobuf C++ code is generated at build time and compiled in
# its own target without the strict warnings.
set(_fl_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_fl_out_dir ${_fl_gen_dir}/swarm/flightlog)
set(_fl_proto ${CMAKE_CURRENT_SOURCE_DIR}/flightlog.proto)
set(_fx_proto ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/foxglove.proto)
file(MAKE_DIRECTORY ${_fl_out_dir})
add_custom_command(
  OUTPUT ${_fl_out_dir}/flightlog.pb.cc ${_fl_out_dir}/flightlog.pb.h
         ${_fl_out_dir}/foxglove/foxglove.pb.cc ${_fl_out_dir}/foxglove/foxglove.pb.h
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${_fl_out_dir}
          ${_fl_proto} ${_fx_proto}
  DEPENDS ${_fl_proto} ${_fx_proto} protobuf::protoc
  COMMENT "protoc flightlog.proto foxglove/foxglove.proto"
  VERBATIM)

add_library(swarm_flightlog_proto STATIC ${_fl_out_dir}/flightlog.pb.cc ${_fl_out_dir}/foxglove/foxglove.pb.cc)
set_target_properties(swarm_flightlog_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(swarm_flightlog_proto PRIVATE -w)
target_include_directories(swarm_flightlog_proto PRIVATE ${_fl_out_dir})
# SYSTEM: the generated header is not held to the project's warnings in including code.
target_include_directories(swarm_flightlog_proto SYSTEM PUBLIC ${_fl_gen_dir})
target_link_libraries(swarm_flightlog_proto PUBLIC protobuf::libprotobuf)

add_library(swarm_flightlog STATIC
  src/flightlog.cpp
  src/csv.cpp
  src/mcap_records.cpp
  src/mcap_writer.cpp
  src/mcap_foxglove.cpp
  src/mcap_export.cpp)
add_library(swarm::flightlog ALIAS swarm_flightlog)
target_include_directories(swarm_flightlog PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_flightlog
  PUBLIC swarm::core swarm_flightlog_proto protobuf::libprotobuf
  PRIVATE swarm::warnings)
