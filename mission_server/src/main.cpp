// swarm_server: the mission server (docs/server.md, docs/api.md; every flag with its
// default: swarm_server --help).
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "swarm/dds/cli.hpp"
#include "swarm/server/dds_bridge.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/service.hpp"
#include "swarm/util/atomic_file.hpp"
#include "swarm/util/version.hpp"

#ifndef SWARM_SOURCE_DIR
#define SWARM_SOURCE_DIR ""
#endif

namespace swarm {
namespace {

namespace fs = std::filesystem;

/// The first existing web UI directory: next to the binary, installed, or the source tree's.
std::string DefaultWebDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates;
  if (!ec) {
    candidates.push_back(exe.parent_path() / "web");
    candidates.push_back(exe.parent_path() / ".." / "share" / "quadswarm" / "web");
  }
  if (std::string(SWARM_SOURCE_DIR).size() > 0) candidates.push_back(fs::path(SWARM_SOURCE_DIR) / "web" / "dist");
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c / "index.html", ec)) return fs::weakly_canonical(c, ec).string();
  }
  return "";
}

}  // namespace

int ServerMain(int argc, char** argv) {
  CLI::App app{std::string("swarm_server ") + kVersion +
               ": the mission server. Takes JSON missions over HTTP (/api/v1), hands them to the agents over DDS, "
               "records every mission's telemetry (SQLite registry + protobuf flight logs) and streams it "
               "(Server-Sent Events). Reference: docs/server.md, docs/api.md."};
  server::HttpOptions http;
  server::ServiceOptions svc;
  dds::ParticipantOptions dds;
  std::string data_dir = "data";
  std::string token_file;
  std::string port_file;
  std::string level = "info";
  bool no_dds = false;
  http.web_dir = "";
  app.add_option("--port", http.port, "HTTP port; 0 picks a free one (see --port-file)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--bind", http.bind, "address to listen on; a non-loopback address needs a token")
      ->capture_default_str();
  app.add_option("--data-dir", data_dir, "registry (registry.sqlite3) and flight logs (logs/<id>.swarmlog)")
      ->capture_default_str();
  app.add_option("--token", http.token,
                 "bearer token required by mutating endpoints (default: $SWARM_SERVER_TOKEN; none: open, "
                 "loopback only)")
      ->envname("SWARM_SERVER_TOKEN");
  app.add_option("--token-file", token_file, "read the token from this file (first line)")->check(CLI::ExistingFile);
  app.add_flag("--auth-reads", http.auth_reads, "require the token for reads (GET) too");
  app.add_option("--tls-cert", http.tls_cert, "serve HTTPS with this PEM certificate (chain); needs --tls-key");
  app.add_option("--tls-key", http.tls_key, "the PEM private key of --tls-cert");
  dds::SecurityFlags security{"", "server"};
  dds::AddParticipantFlags(app, dds, security);
  std::string announce_binding = "auto";
  app.add_option("--announce-binding", announce_binding,
                 "believe an agent's announce only from the participant that writes its state topic: "
                 "auto (on with --security-dir), on, off (docs/security.md)")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  app.add_option("--web-dir", http.web_dir,
                 "web UI served at / (default: web/ next to the binary, or <source>/web/dist; none: an index page)");
  app.add_option("--port-file", port_file, "write the actual port here once listening (for scripts and tests)");
  app.add_option("--start-delay-s", svc.start_delay_s, "mission time 0 is this long after the mission is dispatched")
      ->check(CLI::Range(0.2, 60.0))
      ->capture_default_str();
  app.add_option("--batch-rate-hz", svc.batch_rate_hz, "SSE telemetry batches per second")
      ->check(CLI::Range(1.0, 200.0))
      ->capture_default_str();
  app.add_option("--heartbeat-s", http.heartbeat_s, "SSE heartbeat comment period")
      ->check(CLI::Range(0.1, 60.0))
      ->capture_default_str();
  app.add_option("--agent-timeout-s", svc.agent_timeout_s, "an agent silent this long is lost")
      ->check(CLI::Range(0.2, 600.0))
      ->capture_default_str();
  app.add_option("--recover-timeout-s", svc.recover_timeout_s,
                 "after a restart, how long to wait for the agents of an unfinished mission before marking it "
                 "interrupted")
      ->check(CLI::Range(0.5, 600.0))
      ->capture_default_str();
  app.add_option("--complete-grace-s", svc.complete_grace_s,
                 "after a mission's duration, wait this long for its last samples")
      ->check(CLI::Range(0.1, 600.0))
      ->capture_default_str();
  app.add_option("--storage-probe-s", svc.storage_probe_s,
                 "how often the data directory is checked for space and writability (docs/server.md)")
      ->check(CLI::Range(0.05, 3600.0))
      ->capture_default_str();
  app.add_option("--retain-missions", svc.retain_missions,
                 "retention: keep at most this many finished missions, pruning the earliest finished (flight log "
                 "and registry row; a tombstone answers 410); 0: no bound. Off by default (docs/server.md "
                 "\"Retention\")")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1} << 40))
      ->capture_default_str();
  std::string retain_bytes = "0";
  app.add_option("--retain-bytes", retain_bytes,
                 "retention: prune the earliest finished missions while the data directory holds more than this "
                 "(bytes, or with a suffix K, M, G, T: 500M, 2G); 0: no bound. Off by default")
      ->capture_default_str();
  app.add_option("--max-body-bytes", http.max_body_bytes, "largest accepted request body (larger: 413)")
      ->check(CLI::Range(std::size_t{1024}, std::size_t{64} << 20))
      ->capture_default_str();
  app.add_option("--threads", http.threads, "HTTP connection threads (each SSE client holds one)")
      ->check(CLI::Range(4, 4096))
      ->capture_default_str();
  app.add_option("--max-sse-clients", http.max_sse_clients, "telemetry clients at once (more: 503)")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option("--sse-client-queue", svc.sse_client_queue, "batches an SSE client may lag before it is dropped")
      ->check(CLI::Range(std::size_t{4}, std::size_t{100000}))
      ->capture_default_str();
  app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->capture_default_str();
  app.add_flag("--no-dds", no_dds, "run without DDS (registry, replay and API only; no mission can be flown)");
  app.set_version_flag("--version", kVersion);
  if (auto rc = dds::ParseCommandLine(app, argc, argv)) return *rc;
  if (const auto b = server::ParseByteSize(retain_bytes)) {
    svc.retain_bytes = *b;
  } else {
    std::fprintf(stderr,
                 "swarm_server: --retain-bytes: expected a byte count, optionally with a suffix K, M, G or T "
                 "(e.g. 500M, 2G), found \"%s\"\n",
                 retain_bytes.c_str());
    return 2;
  }
  if (!token_file.empty()) {
    std::ifstream in(token_file);
    std::getline(in, http.token);
    while (!http.token.empty() && (http.token.back() == '\r' || http.token.back() == ' ')) http.token.pop_back();
    if (http.token.empty()) {
      std::fprintf(stderr, "swarm_server: --token-file %s is empty\n", token_file.c_str());
      return 2;
    }
  }
  if (!server::IsLoopback(http.bind) && http.token.empty()) {
    std::fprintf(stderr,
                 "swarm_server: refusing to listen on %s without a token: anyone who can reach it could fly "
                 "missions. Give --token (or $SWARM_SERVER_TOKEN), or bind 127.0.0.1.\n",
                 http.bind.c_str());
    return 2;
  }
  if (const std::string tls_error = server::CheckTlsFiles(http.tls_cert, http.tls_key); !tls_error.empty()) {
    std::fprintf(stderr, "swarm_server: %s\n", tls_error.c_str());
    return 2;
  }
  if (http.web_dir.empty()) http.web_dir = DefaultWebDir();
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e [%^%l%$] %v");

  // Block the stop signals in every thread (DDS and HTTP threads inherit the mask); one
  // thread waits for them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  svc.data_dir = data_dir;
  svc.domain_id = dds.domain_id;
  svc.producer = "swarm_server";
  dds.name = "swarm_server";
  dds::ApplySecurityFlags(security, dds);
  svc.announce_binding = announce_binding == "on" || (announce_binding == "auto" && dds.security.has_value());
  std::unique_ptr<server::MissionService> service;
  std::unique_ptr<server::DdsBridge> bridge;
  std::unique_ptr<server::HttpApi> api;
  try {
    service = std::make_unique<server::MissionService>(svc);
    if (!no_dds) {
      bridge = std::make_unique<server::DdsBridge>(dds, *service, svc.announce_binding);
      service->SetTransport(bridge.get());
    }
    api = std::make_unique<server::HttpApi>(*service, http);
    const int port = api->Bind();
    service->Start();
    if (!port_file.empty()) util::WriteFileAtomically(port_file, std::to_string(port) + "\n");
    const std::string host = http.bind == "0.0.0.0" ? "127.0.0.1" : http.bind;
    const char* scheme = http.tls_cert.empty() ? "http" : "https";
    std::printf(
        "swarm_server %s: listening on %s://%s:%d (API %s://%s:%d/api/v1), data dir %s, DDS %s, auth %s, "
        "web %s\n",
        kVersion, scheme, http.bind.c_str(), port, scheme, host.c_str(), port, fs::absolute(data_dir).c_str(),
        no_dds ? "off"
               : ("domain " + std::to_string(dds.domain_id) +
                  (dds.security ? " (DDS Security, identity " + security.identity + ")" : std::string()))
                     .c_str(),
        http.token.empty() ? "none" : (http.auth_reads ? "bearer token (all)" : "bearer token (mutating)"),
        http.web_dir.empty() ? "(none: index page)" : http.web_dir.c_str());
    std::fflush(stdout);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "swarm_server: %s\n", e.what());
    if (service) service->Stop();
    api.reset();
    bridge.reset();
    return 1;
  }
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    if (sig != 0) spdlog::info("signal {}: stopping", sig);
    api->Stop();
  });
  const bool ok = api->Run();
  if (!ok) spdlog::error("HTTP server stopped with an error");
  // Wake the waiter if Run() ended for another reason.
  pthread_kill(waiter.native_handle(), SIGTERM);
  waiter.join();
  service->Stop();
  api.reset();
  bridge.reset();
  service.reset();
  spdlog::info("stopped");
  return ok ? 0 : 1;
}

}  // namespace swarm

int main(int argc, char** argv) { return swarm::ServerMain(argc, argv); }
