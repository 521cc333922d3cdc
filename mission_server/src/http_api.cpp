#include "swarm/server/http_api.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>
#include <httplib.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <regex>
#include <sstream>
#include <thread>
#include <vector>

#include "swarm/server/replay.hpp"
#include "swarm/server/schema.hpp"
#include "swarm/server/static_files.hpp"
#include "swarm/server/time_util.hpp"
#include "swarm/sim/outputs.hpp"

#ifndef SWARM_VERSION
#define SWARM_VERSION "0.0.0"
#endif

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;

bool IsLoopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

namespace {

/// The oldest OpenSSL error on this thread's queue, as text (and clears the queue).
std::string OpenSslError() {
  const unsigned long e = ERR_get_error();  // NOLINT(google-runtime-int): OpenSSL's type
  ERR_clear_error();
  if (e == 0) return "no OpenSSL error";
  std::array<char, 256> buf{};
  ERR_error_string_n(e, buf.data(), buf.size());
  return buf.data();
}

/// Opens a file for reading, or says why not.
std::string OpenForReading(const std::string& what, const std::string& path, FILE** f) {
  *f = std::fopen(path.c_str(), "rb");
  if (*f == nullptr) return "cannot read " + what + " " + path + ": " + std::strerror(errno);
  return "";
}

}  // namespace

std::string CheckTlsFiles(const std::string& cert_file, const std::string& key_file) {
  if (cert_file.empty() != key_file.empty()) {
    return "--tls-cert and --tls-key go together: give both (HTTPS) or neither (HTTP)";
  }
  if (cert_file.empty()) return "";
  FILE* f = nullptr;
  if (std::string err = OpenForReading("--tls-cert", cert_file, &f); !err.empty()) return err;
  ERR_clear_error();
  X509* cert = PEM_read_X509(f, nullptr, nullptr, nullptr);
  std::fclose(f);
  if (cert == nullptr) {
    return "--tls-cert " + cert_file + " is not a PEM certificate (" + OpenSslError() + ")";
  }
  if (std::string err = OpenForReading("--tls-key", key_file, &f); !err.empty()) {
    X509_free(cert);
    return err;
  }
  EVP_PKEY* key = PEM_read_PrivateKey(f, nullptr, nullptr, nullptr);
  std::fclose(f);
  if (key == nullptr) {
    X509_free(cert);
    return "--tls-key " + key_file + " is not an unencrypted PEM private key (" + OpenSslError() + ")";
  }
  const bool match = X509_check_private_key(cert, key) == 1;
  ERR_clear_error();
  EVP_PKEY_free(key);
  X509_free(cert);
  if (!match) return "--tls-key " + key_file + " is not the private key of the certificate " + cert_file;
  return "";
}

namespace {

/// Plain HTTP, or HTTPS with the options' certificate and key (checked by CheckTlsFiles).
std::unique_ptr<httplib::Server> MakeServer(const HttpOptions& opt) {
  if (opt.tls_cert.empty() && opt.tls_key.empty()) return std::make_unique<httplib::Server>();
  if (const std::string err = CheckTlsFiles(opt.tls_cert, opt.tls_key); !err.empty()) throw std::runtime_error(err);
  auto s = std::make_unique<httplib::SSLServer>(opt.tls_cert.c_str(), opt.tls_key.c_str());
  if (!s->is_valid()) {
    throw std::runtime_error("TLS: cannot use the certificate " + opt.tls_cert + " with the key " + opt.tls_key +
                             " (" + OpenSslError() + ")");
  }
  // TLS 1.2 at least (cpp-httplib 0.11 allows 1.1).
  SSL_CTX_set_min_proto_version(s->ssl_context(), TLS1_2_VERSION);
  return s;
}

constexpr std::array<double, 12> kLatencyBuckets_s{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                   0.05,   0.1,   0.25,   0.5,   1.0,  2.5};
constexpr std::size_t kDrainLimit = std::size_t{64} << 20;  // bodies up to this are read, then 413

struct RouteStats {
  std::array<std::uint64_t, kLatencyBuckets_s.size()> buckets{};
  std::uint64_t count = 0;
  double sum_s = 0.0;
  std::map<std::pair<std::string, int>, std::uint64_t> by_method_code;
};

struct Ctx {
  const httplib::Request& req;
  httplib::Response& res;
  std::smatch m;
  std::string body;
  bool body_too_large = false;
};

struct Route {
  std::string method;
  std::regex re;
  std::string name;  ///< template, also the metrics label
  bool mutating = false;
  std::function<void(Ctx&)> fn;
};

void SendJson(httplib::Response& res, int status, const json& j) {
  res.status = status;
  // Invalid UTF-8 from the request (a path, a query value, a header echoed in an error
  // message) becomes U+FFFD: a strict dump throws, and the error reply turned into a 500.
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n", "application/json");
}

void SendError(httplib::Response& res, const ApiError& e) {
  SendJson(res, e.status(), e.Body());
  if (e.status() == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"swarm\"");
}

std::string CodeForStatus(int status) {
  switch (status) {
    case 400: return "bad_request";
    case 401: return "unauthorized";
    case 403: return "forbidden";
    case 404: return "not_found";
    case 405: return "method_not_allowed";
    case 408: return "request_timeout";
    case 413: return "payload_too_large";
    case 414: return "uri_too_long";
    case 415: return "unsupported_media_type";
    case 416: return "range_not_satisfiable";
    case 431: return "headers_too_large";
    case 503: return "unavailable";
    default: return status >= 500 ? "internal" : "bad_request";
  }
}

bool ConstantTimeEqual(std::string_view a, std::string_view b) {
  unsigned diff = a.size() == b.size() ? 0U : 1U;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned>(static_cast<unsigned char>(a[i]) ^
                                  static_cast<unsigned char>(b.empty() ? 0 : b[i % b.size()]));
  }
  return diff == 0;
}

void AllowParams(const httplib::Request& req, std::initializer_list<std::string_view> allowed) {
  for (const auto& [k, v] : req.params) {
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
      std::string list;
      for (const auto a : allowed) list += (list.empty() ? "\"" : ", \"") + std::string(a) + "\"";
      throw ApiError(400, "unknown_parameter",
                     "unknown query parameter \"" + k + "\"" +
                         (list.empty() ? "; this endpoint takes none" : "; allowed: " + list),
                     "query." + k);
    }
    if (req.get_param_value_count(k) > 1) {
      throw ApiError(400, "duplicate_parameter", "query parameter \"" + k + "\" given more than once", "query." + k);
    }
  }
}

std::int64_t IntParam(const httplib::Request& req, const std::string& name, std::int64_t def, std::int64_t lo,
                      std::int64_t hi) {
  if (!req.has_param(name)) return def;
  const std::string v = req.get_param_value(name);
  std::int64_t x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || r.ec != std::errc{} || r.ptr != v.data() + v.size()) {
    throw ApiError(400, "invalid_parameter",
                   "query parameter " + name + ": expected an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "], found \"" + v + "\"",
                   "query." + name);
  }
  if (x < lo || x > hi) {
    throw ApiError(400, "invalid_parameter",
                   "query parameter " + name + ": expected an integer in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "], found " + v,
                   "query." + name);
  }
  return x;
}

double NumParam(const httplib::Request& req, const std::string& name, double def, double lo, double hi) {
  if (!req.has_param(name)) return def;
  const std::string v = req.get_param_value(name);
  double x = 0.0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || r.ec != std::errc{} || r.ptr != v.data() + v.size() || !std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream m;
    m << "query parameter " << name << ": expected a number in [" << lo << ", " << hi << "], found \"" << v << "\"";
    throw ApiError(400, "invalid_parameter", m.str(), "query." + name);
  }
  return x;
}

std::optional<std::uint64_t> LastEventId(const httplib::Request& req) {
  std::string v;
  std::string where;
  if (req.has_header("Last-Event-ID")) {
    v = req.get_header_value("Last-Event-ID");
    where = "header.Last-Event-ID";
  } else if (req.has_param("last_event_id")) {
    v = req.get_param_value("last_event_id");
    where = "query.last_event_id";
  } else {
    return std::nullopt;
  }
  std::uint64_t x = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || r.ec != std::errc{} || r.ptr != v.data() + v.size()) {
    throw ApiError(400, where.rfind("header", 0) == 0 ? "invalid_header" : "invalid_parameter",
                   "Last-Event-ID: expected a batch id (a non-negative integer), found \"" + v + "\"", where);
  }
  return x;
}

std::string RandomSuffix() {
  static std::atomic<std::uint64_t> n{0};
  std::random_device rd;
  return std::to_string(rd()) + "-" + std::to_string(n.fetch_add(1));
}

}  // namespace

struct HttpApi::Impl {
  MissionService& svc;
  HttpOptions opt;
  std::unique_ptr<httplib::Server> owned_server;  ///< an httplib::SSLServer with TLS
  httplib::Server& server;
  std::vector<Route> routes;
  int port = -1;
  std::atomic<bool> stopping{false};
  std::atomic<int> sse_clients{0};
  std::atomic<std::uint64_t> sse_sessions{0};
  std::mutex stats_mu;
  std::map<std::string, RouteStats> stats;

  Impl(MissionService& s, HttpOptions o)
      : svc(s), opt(std::move(o)), owned_server(MakeServer(opt)), server(*owned_server) {}

  void Setup();
  void AddRoutes();
  void Dispatch(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader* reader);
  void CheckAuth(const httplib::Request& req) const;
  void Record(const std::string& route, const std::string& method, int code, double seconds);
  std::string MetricsText();
  void ServeStatic(Ctx& c);
  void ServeTelemetry(Ctx& c, bool mission);
  void ServeLog(Ctx& c);
};

// ---- SSE -------------------------------------------------------------------------------

namespace {

class SseSession {
 public:
  SseSession(const HttpOptions& opt, const std::atomic<bool>& stopping, std::size_t queue, std::string first,
             std::string mission_id)
      : opt_(opt), stopping_(stopping), queue_(queue), first_(std::move(first)), mission_id_(std::move(mission_id)) {}

  std::shared_ptr<Subscription> live;
  std::unique_ptr<LogReplayer> replay;
  double speed = 1.0;
  std::string end_reason = "end";

  /// One step of the chunked provider: false ends the response (client gone).
  bool Step(httplib::DataSink& sink) {
    try {
      return StepImpl(sink);
    } catch (const std::exception& e) {
      spdlog::warn("SSE: {}", e.what());
      const std::string t = ": error: " + std::string(e.what()) + "\n\n";
      sink.write(t.data(), t.size());
      sink.done();
      return true;
    }
  }

  void Cancel() {
    if (live) live->Cancel();
  }

 private:
  bool Write(httplib::DataSink& sink, const std::string& s) {
    if (!sink.write(s.data(), s.size())) return false;
    last_write_ = MonoNs();
    return true;
  }
  bool End(httplib::DataSink& sink) {
    const json d = {{"mission_id", mission_id_.empty() ? json(nullptr) : json(mission_id_)}, {"reason", end_reason}};
    if (!Write(sink, "event: end\ndata: " + d.dump() + "\n\n")) return false;
    sink.done();
    return true;
  }
  std::chrono::milliseconds WaitSlice() const {
    const auto hb = static_cast<std::int64_t>(opt_.heartbeat_s * 1e9);
    const std::int64_t left = std::max<std::int64_t>(0, last_write_ + hb - MonoNs());
    return std::chrono::milliseconds(std::clamp<std::int64_t>(left / 1'000'000, 1, 250));
  }
  bool MaybeHeartbeat(httplib::DataSink& sink) {
    if (MonoNs() - last_write_ >= static_cast<std::int64_t>(opt_.heartbeat_s * 1e9)) {
      return Write(sink, ": heartbeat\n\n");
    }
    return true;
  }

  bool StepImpl(httplib::DataSink& sink) {
    if (stopping_.load()) {
      end_reason = "server_stopping";
      return End(sink);
    }
    if (!sent_first_) {
      sent_first_ = true;
      return Write(sink, "retry: 2000\n: swarm_server telemetry\n\n" + first_);
    }
    if (live) {
      SseEvent e;
      switch (live->Next(e, WaitSlice())) {
        case Subscription::Pop::kEvent:
          return Write(sink, *e.text);
        case Subscription::Pop::kTimeout:
          return MaybeHeartbeat(sink);
        case Subscription::Pop::kClosed:
          end_reason = "mission_finished";
          return End(sink);
        case Subscription::Pop::kDropped:
          spdlog::warn("SSE: a client fell behind by {} batches and was dropped", queue_);
          return false;
      }
      return false;
    }
    if (replay) {
      if (!pending_) {
        SseEvent e;
        double t = 0.0;
        if (!replay->Next(e, t)) {
          end_reason = replay->truncated() ? "log_truncated" : "replay_finished";
          return End(sink);
        }
        pending_ = std::make_pair(std::move(e), t);
      }
      if (speed > 0.0) {
        const std::int64_t now = MonoNs();
        if (std::isnan(t0_s_)) {
          t0_s_ = pending_->second;
          t0_mono_ = now;
        }
        const auto due = t0_mono_ + static_cast<std::int64_t>((pending_->second - t0_s_) / speed * 1e9);
        if (now < due) {
          const auto slice = std::min<std::int64_t>(due - now, WaitSlice().count() * 1'000'000);
          std::this_thread::sleep_for(std::chrono::nanoseconds(slice));
          return MaybeHeartbeat(sink);
        }
      }
      const bool ok = Write(sink, *pending_->first.text);
      pending_.reset();
      return ok;
    }
    end_reason = "no_flight_log";
    return End(sink);
  }

  const HttpOptions& opt_;
  const std::atomic<bool>& stopping_;
  std::size_t queue_;
  std::string first_;
  std::string mission_id_;
  bool sent_first_ = false;
  std::int64_t last_write_ = MonoNs();
  double t0_s_ = std::nan("");
  std::int64_t t0_mono_ = 0;
  std::optional<std::pair<SseEvent, double>> pending_;
};

}  // namespace

void HttpApi::Impl::ServeTelemetry(Ctx& c, bool mission) {
  AllowParams(c.req, mission ? std::initializer_list<std::string_view>{"speed", "last_event_id"}
                             : std::initializer_list<std::string_view>{"last_event_id"});
  const std::optional<std::uint64_t> last = LastEventId(c.req);
  const double speed = mission ? NumParam(c.req, "speed", 1.0, 0.0, 1000.0) : 1.0;
  std::shared_ptr<SseSession> s;
  if (mission) {
    const std::string id = c.m[1].str();
    MissionService::MissionTelemetry t = svc.OpenMissionTelemetry(id, last);
    s = std::make_shared<SseSession>(opt, stopping, svc.options().sse_client_queue, t.status_event, id);
    if (t.live) {
      s->live = t.live;
    } else if (!t.log.empty()) {
      ReplayOptions ro;
      ro.period_s = svc.batch_period_s();
      ro.after_id = last.value_or(0);
      ro.mission_id = id;
      ro.stale_s = svc.options().stale_s;
      try {
        s->replay = std::make_unique<LogReplayer>(t.log, ro);
      } catch (const flightlog::FlightLogError& e) {
        throw ApiError(500, "corrupt_flight_log", std::string("cannot replay the flight log: ") + e.what(), "url.id");
      }
      s->speed = speed;
    }
  } else {
    s = std::make_shared<SseSession>(opt, stopping, svc.options().sse_client_queue, "", "");
    s->live = svc.OpenLiveTelemetry(last);
  }
  if (sse_clients.fetch_add(1) >= opt.max_sse_clients) {
    sse_clients.fetch_sub(1);
    s->Cancel();
    throw ApiError(503, "too_many_clients",
                   "too many telemetry clients (" + std::to_string(opt.max_sse_clients) + "); try again later", "url");
  }
  sse_sessions.fetch_add(1);
  c.res.set_header("Cache-Control", "no-cache");
  c.res.set_header("X-Accel-Buffering", "no");
  c.res.status = 200;
  c.res.set_chunked_content_provider(
      "text/event-stream", [s](std::size_t, httplib::DataSink& sink) { return s->Step(sink); },
      [this, s](bool) {
        s->Cancel();
        sse_clients.fetch_sub(1);
      });
}

// ---- log download ----------------------------------------------------------------------

void HttpApi::Impl::ServeLog(Ctx& c) {
  AllowParams(c.req, {"format"});
  const std::string id = c.m[1].str();
  const std::string format = c.req.has_param("format") ? c.req.get_param_value("format") : "protobuf";
  if (format != "protobuf" && format != "csv") {
    throw ApiError(400, "invalid_parameter",
                   "query parameter format: expected \"protobuf\" or \"csv\", found \"" + format + "\"", "query.format");
  }
  const fs::path log = svc.LogFile(id);
  if (format == "csv") {
    bool truncated = false;
    sim::FlightRecording rec;
    try {
      rec = sim::ReadRecording(log, &truncated);
    } catch (const std::exception& e) {
      throw ApiError(500, "corrupt_flight_log", std::string("cannot read the flight log: ") + e.what(), "url.id");
    }
    const fs::path tmp = svc.options().data_dir / "tmp" / (id + "-" + RandomSuffix() + ".csv");
    std::string body;
    try {
      sim::WriteTelemetryCsv(rec, tmp);
      std::ifstream in(tmp, std::ios::binary);
      std::ostringstream ss;
      ss << in.rdbuf();
      body = ss.str();
    } catch (const std::exception& e) {
      std::error_code ec;
      fs::remove(tmp, ec);
      if (const StorageStatus st = svc.Storage(); !st.ok()) {
        throw ApiError(503, StorageErrorCode(st.state),
                       "CSV export needs room in the data directory: " + st.message +
                           "; the protobuf log (format=protobuf) is served without it",
                       "", json{{"storage", ToString(st.state)}});
      }
      throw ApiError(500, "internal", std::string("CSV export failed: ") + e.what(), "");
    }
    std::error_code ec;
    fs::remove(tmp, ec);
    c.res.status = 200;
    c.res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".csv\"");
    c.res.set_header("X-Swarm-Log-Truncated", truncated ? "true" : "false");
    c.res.set_content(body, "text/csv; charset=utf-8");
    return;
  }
  std::error_code ec;
  const auto size = static_cast<std::size_t>(fs::file_size(log, ec));
  if (ec) throw ApiError(500, "internal", "cannot stat the flight log: " + ec.message(), "url.id");
  auto in = std::make_shared<std::ifstream>(log, std::ios::binary);
  if (!*in) throw ApiError(500, "internal", "cannot open the flight log", "url.id");
  c.res.status = 200;
  c.res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".swarmlog\"");
  c.res.set_content_provider(size, "application/x-protobuf",
                             [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               std::array<char, 65536> buf{};
                               in->clear();
                               in->seekg(static_cast<std::streamoff>(offset));
                               const auto n = static_cast<std::streamsize>(std::min(length, buf.size()));
                               in->read(buf.data(), n);
                               const std::streamsize got = in->gcount();
                               if (got <= 0) return false;
                               return sink.write(buf.data(), static_cast<std::size_t>(got));
                             });
}

// ---- static ------------------------------------------------------------------------------

void HttpApi::Impl::ServeStatic(Ctx& c) {
  const std::string& path = c.req.path;
  if (!opt.web_dir.empty()) {
    if (const auto file = ResolveStatic(opt.web_dir, path)) {
      std::ifstream in(*file, std::ios::binary);
      std::ostringstream ss;
      ss << in.rdbuf();
      c.res.status = 200;
      c.res.set_content(ss.str(), std::string(ContentTypeOf(*file)));
      return;
    }
  }
  if (path == "/" || path == "/index.html") {
    c.res.status = 200;
    c.res.set_content(FallbackIndexHtml(SWARM_VERSION), "text/html; charset=utf-8");
    return;
  }
  throw ApiError(404, "not_found", "no such path: " + path, "url");
}

// ---- routing -----------------------------------------------------------------------------

void HttpApi::Impl::CheckAuth(const httplib::Request& req) const {
  if (opt.token.empty()) return;
  if (!req.has_header("Authorization")) {
    throw ApiError(401, "missing_token", "this endpoint needs the header 'Authorization: Bearer <token>'",
                   "header.Authorization");
  }
  const std::string v = req.get_header_value("Authorization");
  constexpr std::string_view kBearer = "Bearer ";
  if (v.size() <= kBearer.size() || v.compare(0, kBearer.size(), kBearer) != 0) {
    throw ApiError(401, "invalid_token", "the Authorization header must be 'Bearer <token>'", "header.Authorization");
  }
  if (!ConstantTimeEqual(std::string_view(v).substr(kBearer.size()), opt.token)) {
    throw ApiError(401, "invalid_token", "wrong bearer token", "header.Authorization");
  }
}

void HttpApi::Impl::AddRoutes() {
  auto add = [this](std::string method, std::string re, std::string name, bool mutating, std::function<void(Ctx&)> f) {
    routes.push_back({std::move(method), std::regex(re), std::move(name), mutating, std::move(f)});
  };
  const std::string id = "(m-[0-9]{6,18})";
  add("GET", "/api/v1/?", "/api/v1", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    SendJson(c.res, 200,
             {{"name", "swarm_server"},
              {"version", SWARM_VERSION},
              {"endpoints",
               {"POST /api/v1/missions", "GET /api/v1/missions?status=&limit=&offset=", "GET /api/v1/missions/{id}",
                "POST /api/v1/missions/{id}/abort", "GET /api/v1/missions/{id}/telemetry?speed=",
                "GET /api/v1/missions/{id}/log?format=protobuf|csv", "GET /api/v1/agents", "GET /api/v1/telemetry",
                "GET /api/v1/health", "GET /api/v1/schema/mission", "GET /metrics"}},
              {"auth", opt.token.empty() ? "none" : (opt.auth_reads ? "bearer (all endpoints)" : "bearer (mutating)")}});
  });
  add("GET", "/api/v1/health", "/api/v1/health", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    json h = svc.Health();
    h["http"] = {{"port", port}, {"sse_clients", sse_clients.load()}, {"auth", !opt.token.empty()},
                 {"tls", !opt.tls_cert.empty()}};
    SendJson(c.res, 200, h);
  });
  add("GET", "/api/v1/schema/mission", "/api/v1/schema/mission", false, [](Ctx& c) {
    AllowParams(c.req, {});
    c.res.status = 200;
    c.res.set_content(std::string(MissionSchemaJson()), "application/schema+json");
  });
  add("POST", "/api/v1/missions", "/api/v1/missions", true, [this](Ctx& c) {
    AllowParams(c.req, {});
    const std::string ct = c.req.get_header_value("Content-Type");
    std::string media = ct.substr(0, ct.find(';'));
    media.erase(media.find_last_not_of(" \t") + 1);
    std::transform(media.begin(), media.end(), media.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    if (media != "application/json") {
      throw ApiError(415, "unsupported_media_type",
                     "the body must be a JSON mission with Content-Type: application/json" +
                         (ct.empty() ? std::string(" (no Content-Type given)") : ", found \"" + ct + "\""),
                     "header.Content-Type");
    }
    if (c.body_too_large) {
      throw ApiError(413, "payload_too_large",
                     "the body is larger than " + std::to_string(opt.max_body_bytes) + " bytes", "");
    }
    const json r = svc.Submit(c.body);
    c.res.set_header("Location", "/api/v1/missions/" + r.at("id").get<std::string>());
    SendJson(c.res, 201, r);
  });
  add("GET", "/api/v1/missions", "/api/v1/missions", false, [this](Ctx& c) {
    AllowParams(c.req, {"status", "limit", "offset"});
    std::optional<MissionStatus> st;
    if (c.req.has_param("status")) {
      const std::string v = c.req.get_param_value("status");
      st = ParseMissionStatus(v);
      if (!st) {
        throw ApiError(400, "invalid_parameter",
                       "query parameter status: expected one of pending, running, completed, aborted, failed, "
                       "interrupted, found \"" + v + "\"",
                       "query.status");
      }
    }
    const std::int64_t limit = IntParam(c.req, "limit", 50, 1, 500);
    const std::int64_t offset = IntParam(c.req, "offset", 0, 0, std::int64_t{1} << 40);
    SendJson(c.res, 200, svc.ListMissions(st, limit, offset));
  });
  add("GET", "/api/v1/missions/" + id, "/api/v1/missions/{id}", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    SendJson(c.res, 200, svc.GetMission(c.m[1].str()));
  });
  add("POST", "/api/v1/missions/" + id + "/abort", "/api/v1/missions/{id}/abort", true, [this](Ctx& c) {
    AllowParams(c.req, {});
    SendJson(c.res, 200, svc.Abort(c.m[1].str()));
  });
  add("GET", "/api/v1/missions/" + id + "/telemetry", "/api/v1/missions/{id}/telemetry", false,
      [this](Ctx& c) { ServeTelemetry(c, true); });
  add("GET", "/api/v1/missions/" + id + "/log", "/api/v1/missions/{id}/log", false, [this](Ctx& c) { ServeLog(c); });
  // A malformed mission id is an unknown mission (not an unknown route).
  for (const std::string suffix : {"", "/abort", "/telemetry", "/log"}) {
    add(suffix == "/abort" ? "POST" : "GET", "/api/v1/missions/([^/]+)" + suffix, "/api/v1/missions/{id}" + suffix,
        suffix == "/abort", [](Ctx& c) {
          throw ApiError(404, "not_found",
                         "no mission with id '" + c.m[1].str() + "' (ids look like m-000001)", "url.id");
        });
  }
  add("GET", "/api/v1/agents", "/api/v1/agents", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    SendJson(c.res, 200, {{"agents", svc.Agents()}});
  });
  add("GET", "/api/v1/telemetry", "/api/v1/telemetry", false, [this](Ctx& c) { ServeTelemetry(c, false); });
  auto metrics = [this](Ctx& c) {
    AllowParams(c.req, {});
    c.res.status = 200;
    c.res.set_content(MetricsText(), "text/plain; version=0.0.4; charset=utf-8");
  };
  add("GET", "/metrics", "/metrics", false, metrics);
  add("GET", "/api/v1/metrics", "/metrics", false, metrics);
}

void HttpApi::Impl::Record(const std::string& route, const std::string& method, int code, double seconds) {
  std::lock_guard<std::mutex> lock(stats_mu);
  RouteStats& s = stats[route];
  for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
    if (seconds <= kLatencyBuckets_s[i]) ++s.buckets[i];
  }
  ++s.count;
  s.sum_s += seconds;
  ++s.by_method_code[{method, code}];
}

std::string HttpApi::Impl::MetricsText() {
  std::ostringstream o;
  o << svc.PrometheusText();
  o << "# HELP swarm_sse_clients Connected Server-Sent-Events clients.\n# TYPE swarm_sse_clients gauge\n"
    << "swarm_sse_clients " << sse_clients.load() << "\n";
  o << "# HELP swarm_sse_sessions_total SSE sessions opened since the server started.\n"
    << "# TYPE swarm_sse_sessions_total counter\nswarm_sse_sessions_total " << sse_sessions.load() << "\n";
  std::lock_guard<std::mutex> lock(stats_mu);
  o << "# HELP swarm_http_requests_total HTTP requests by route, method and status code.\n"
    << "# TYPE swarm_http_requests_total counter\n";
  for (const auto& [route, s] : stats) {
    for (const auto& [mc, n] : s.by_method_code) {
      o << "swarm_http_requests_total{route=\"" << route << "\",method=\"" << mc.first << "\",code=\"" << mc.second
        << "\"} " << n << "\n";
    }
  }
  o << "# HELP swarm_http_request_duration_seconds Time to handle a request (SSE: until streaming starts).\n"
    << "# TYPE swarm_http_request_duration_seconds histogram\n";
  for (const auto& [route, s] : stats) {
    for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
      o << "swarm_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"" << kLatencyBuckets_s[i]
        << "\"} " << s.buckets[i] << "\n";
    }
    o << "swarm_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} " << s.count << "\n";
    o << "swarm_http_request_duration_seconds_sum{route=\"" << route << "\"} " << s.sum_s << "\n";
    o << "swarm_http_request_duration_seconds_count{route=\"" << route << "\"} " << s.count << "\n";
  }
  return o.str();
}

void HttpApi::Impl::Dispatch(const httplib::Request& req, httplib::Response& res,
                             const httplib::ContentReader* reader) {
  const std::int64_t t0 = MonoNs();
  Ctx c{req, res, {}, {}, false};
  std::string route_name = "unmatched";
  try {
    // No Content-Length and not chunked: no body (httplib would read until the client closes).
    const bool has_body = req.has_header("Content-Length") ||
                          req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos;
    if (reader != nullptr && has_body) {
      // Read (and past the limit, drain) the body, so the client always gets the JSON 413.
      (*reader)([&](const char* data, std::size_t len) {
        if (!c.body_too_large) {
          if (c.body.size() + len > opt.max_body_bytes) {
            c.body_too_large = true;
            c.body.clear();
            c.body.shrink_to_fit();
          } else {
            c.body.append(data, len);
          }
        }
        return true;
      });
    }
    const Route* match = nullptr;
    std::vector<std::string> allow;
    for (const Route& r : routes) {
      std::smatch m;
      if (!std::regex_match(req.path, m, r.re)) continue;
      const bool method_ok = r.method == req.method || (r.method == "GET" && req.method == "HEAD");
      if (method_ok && match == nullptr) {
        match = &r;
        c.m = m;
      }
      if (std::find(allow.begin(), allow.end(), r.method) == allow.end()) allow.push_back(r.method);
    }
    if (match == nullptr && !allow.empty()) {
      std::string list;
      for (const auto& a : allow) list += (list.empty() ? "" : ", ") + a;
      if (std::find(allow.begin(), allow.end(), "GET") != allow.end()) list += ", HEAD";
      res.set_header("Allow", list);
      if (req.method == "OPTIONS") {
        res.status = 204;
        route_name = "OPTIONS";
      } else {
        throw ApiError(405, "method_not_allowed", req.method + " is not allowed on " + req.path + "; allowed: " + list,
                       "url");
      }
    } else if (match == nullptr) {
      const bool api = req.path.rfind("/api/", 0) == 0 || req.path == "/api";
      if (!api && (req.method == "GET" || req.method == "HEAD")) {
        route_name = "static";
        ServeStatic(c);
      } else if (!api) {
        res.set_header("Allow", "GET, HEAD");
        throw ApiError(405, "method_not_allowed", req.method + " is not allowed on " + req.path, "url");
      } else {
        throw ApiError(404, "not_found", "no such endpoint: " + req.path + " (see GET /api/v1)", "url");
      }
    } else {
      route_name = match->name;
      if (match->mutating || opt.auth_reads) CheckAuth(req);
      match->fn(c);
    }
  } catch (const ApiError& e) {
    SendError(res, e);
  } catch (const std::exception& e) {
    spdlog::error("HTTP {} {}: {}", req.method, req.path, e.what());
    SendError(res, ApiError(500, "internal", std::string("internal error: ") + e.what(), ""));
  }
  Record(route_name, req.method, res.status, static_cast<double>(MonoNs() - t0) * 1e-9);
}

void HttpApi::Impl::Setup() {
  // SO_REUSEADDR only: cpp-httplib's default also sets SO_REUSEPORT, with which a second server
  // started on a port already in use binds without error and the kernel shares the
  // connections between the two (seen in the multi-host test: requests for one server's
  // missions answered 404 by the other).
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  AddRoutes();
  const int threads = std::max(4, opt.threads);
  server.new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
  server.set_payload_max_length(kDrainLimit);
  server.set_tcp_nodelay(true);
  server.set_keep_alive_max_count(1000);
  server.set_keep_alive_timeout(5);
  const auto rt = static_cast<time_t>(opt.read_timeout_s);
  server.set_read_timeout(rt, 0);
  server.set_write_timeout(5, 0);  // a client that stops reading an SSE stream is cut after 5 s
  auto get = [this](const httplib::Request& req, httplib::Response& res) { Dispatch(req, res, nullptr); };
  auto with_body = [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& r) {
    Dispatch(req, res, &r);
  };
  server.Get(".*", get);
  server.Options(".*", get);
  server.Post(".*", with_body);
  server.Put(".*", with_body);
  server.Patch(".*", with_body);
  server.Delete(".*", with_body);
  server.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const std::string msg = res.status == 413   ? "the request body is too large"
                            : res.status == 404 ? "no such path: " + req.path
                                                : "bad request (" + std::to_string(res.status) + ")";
    SendError(res, ApiError(res.status, CodeForStatus(res.status), msg, res.status == 413 ? "" : "url"));
    return httplib::Server::HandlerResponse::Handled;
  }));
  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    SendError(res, ApiError(500, "internal", "internal error: " + what, ""));
  });
  server.set_logger([](const httplib::Request& req, const httplib::Response& res) {
    spdlog::debug("HTTP {} {} -> {}", req.method, req.path, res.status);
  });
}

// ---- HttpApi ---------------------------------------------------------------------------

HttpApi::HttpApi(MissionService& service, HttpOptions options)
    : impl_(std::make_unique<Impl>(service, std::move(options))) {
  impl_->Setup();
}

HttpApi::~HttpApi() { Stop(); }

int HttpApi::Bind() {
  if (impl_->opt.port == 0) {
    impl_->port = impl_->server.bind_to_any_port(impl_->opt.bind);
  } else if (impl_->server.bind_to_port(impl_->opt.bind, impl_->opt.port)) {
    impl_->port = impl_->opt.port;
  } else {
    impl_->port = -1;
  }
  if (impl_->port <= 0) {
    throw std::runtime_error("cannot listen on " + impl_->opt.bind + ":" + std::to_string(impl_->opt.port) +
                             " (address in use, or not an address of this host?)");
  }
  return impl_->port;
}

bool HttpApi::Run() { return impl_->server.listen_after_bind(); }

void HttpApi::Stop() {
  if (!impl_) return;
  impl_->stopping.store(true);
  if (impl_->server.is_running()) impl_->server.stop();
}

int HttpApi::port() const { return impl_->port; }

}  // namespace swarm::server
