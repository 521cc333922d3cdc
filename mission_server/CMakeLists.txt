# mission_server/: the HTTP front door (ARCHITECTURE.md "Mission server"; docs/server.md, docs/api.md).
#   swarm::server       HTTP-free logic: registry (SQLite), flight-log recorder, telemetry hub,
#                       formation metrics, log replay, mission service, DDS bridge
#   swarm::server_http  REST + SSE on cpp-httplib (routes, auth, error shape, static files)
#   swarm_server        the executable
find_package(PkgConfig REQUIRED)
# Debian's cpp-httplib is a compiled library: its .pc file carries the feature macros that the
# header must see (OpenSSL, zlib, brotli), or the class layouts would not match the library.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)  # TLS (--tls-cert/--tls-key): the certificate checks in http_tls.cpp

# The mission JSON Schema, embedded so that GET /api/v1/schema/mission needs no source tree.
file(READ ${PROJECT_SOURCE_DIR}/docs/mission.schema.json SWARM_MISSION_SCHEMA_JSON)
configure_file(src/schema.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/gen/schema.cpp @ONLY)
# The OpenAPI description (GET /api/v1/openapi.json), embedded the same way; openapi.cpp
# inlines the mission schema into it.
file(READ ${PROJECT_SOURCE_DIR}/docs/openapi.json SWARM_OPENAPI_JSON)
configure_file(src/openapi.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/gen/openapi.cpp @ONLY)
# Both documents are read at configure time: an edit of either re-runs the configure step.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${PROJECT_SOURCE_DIR}/docs/mission.schema.json ${PROJECT_SOURCE_DIR}/docs/openapi.json)

add_library(swarm_server_lib STATIC
  src/registry.cpp
  src/recorder.cpp
  src/telemetry_hub.cpp
  src/telemetry_json.cpp
  src/formation_metrics.cpp
  src/separation_watch.cpp
  src/avoidance_watch.cpp
  src/safety_events.cpp
  src/replay.cpp
  src/service.cpp
  src/mission_lifecycle.cpp
  src/storage_guard.cpp
  src/retention.cpp
  src/telemetry_streams.cpp
  src/mission_requests.cpp
  src/mission_revisions.cpp
  src/json_views.cpp
  src/prometheus_text.cpp
  src/prometheus_writer.cpp
  src/dds_bridge.cpp
  src/time_util.cpp
  src/storage.cpp
  src/openapi.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/gen/schema.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/gen/openapi.cpp
)
add_library(swarm::server ALIAS swarm_server_lib)
target_include_directories(swarm_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_server_lib
  PUBLIC swarm::core swarm::flightlog swarm::dds swarm::util nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE SQLite::SQLite3 spdlog::spdlog swarm::warnings)

add_library(swarm_server_http STATIC
  src/http_api.cpp
  src/http_routes.cpp
  src/http_requests.cpp
  src/http_responses.cpp
  src/http_sse.cpp
  src/http_files.cpp
  src/http_metrics.cpp
  src/http_tls.cpp
  src/static_files.cpp
)
add_library(swarm::server_http ALIAS swarm_server_http)
target_link_libraries(swarm_server_http
  PUBLIC swarm::server PkgConfig::HTTPLIB OpenSSL::SSL OpenSSL::Crypto
  PRIVATE spdlog::spdlog swarm::warnings)

add_executable(swarm_server src/main.cpp)
target_link_libraries(swarm_server PRIVATE swarm::server_http CLI11::CLI11 spdlog::spdlog swarm::warnings)
target_compile_definitions(swarm_server PRIVATE SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

install(TARGETS swarm_server RUNTIME DESTINATION bin)

# The server records and exports flight logs with swarm::flightlog alone: the in-process
# simulator (swarm::simlib) is not part of it. It speaks DDS through swarm::dds: no agent code
# (the runner, its publisher, its record) is part of it either.
swarm_check_link_closure(swarm_server "swarm_sim_lib|simlib|swarm_agent|swarm::agent")
