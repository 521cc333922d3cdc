// The REST + SSE layer on cpp-httplib (docs/api.md): routes under /api/v1, bearer-token
// auth on mutating endpoints, one JSON error shape for everything (also unknown paths,
// wrong methods, oversized bodies), SSE telemetry with heartbeats and Last-Event-ID, the
// Prometheus endpoint, and the web UI's static files at "/". httplib stays in the .cpp.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "swarm/server/service.hpp"

namespace swarm::server {

struct HttpOptions {
  std::string bind = "127.0.0.1";
  int port = 8080;                                    ///< 0: any free port (see HttpApi::port())
  std::string token;                                  ///< bearer token; empty: no auth (loopback only)
  bool auth_reads = false;                            ///< also require the token for GET endpoints
  std::size_t max_body_bytes = std::size_t{4} << 20;  ///< larger bodies: 413
  std::string web_dir;                                ///< static files at "/"; empty or missing: a small index page
  double heartbeat_s = 5.0;                           ///< SSE comment when nothing else was sent for this long
  int threads = 256;                                  ///< connection threads (each SSE client holds one)
  int max_sse_clients = 200;                          ///< more: 503
  double read_timeout_s = 10.0;
  std::string tls_cert;  ///< PEM certificate (chain); with tls_key: HTTPS (docs/server.md "TLS")
  std::string tls_key;   ///< PEM private key of tls_cert
};

/// true for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopback(const std::string& host);

/// Checks a TLS certificate and key before the server starts: each file readable, the
/// certificate a PEM X.509 certificate, the key a PEM private key that matches it. Returns
/// "" if they are usable, else a message naming the file and what is wrong with it.
std::string CheckTlsFiles(const std::string& cert_file, const std::string& key_file);

class HttpApi {
 public:
  HttpApi(MissionService& service, HttpOptions options);
  ~HttpApi();
  HttpApi(const HttpApi&) = delete;
  HttpApi& operator=(const HttpApi&) = delete;

  /// Binds the listening socket; returns the port (the chosen one for port 0). Throws
  /// std::runtime_error if the address cannot be bound.
  int Bind();
  /// Serves until Stop(); returns false if the server failed.
  bool Run();
  /// Stops accepting, ends SSE streams; Run() returns. Safe from any thread.
  void Stop();
  [[nodiscard]] int port() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarm::server
