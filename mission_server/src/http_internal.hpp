// Private to mission_server/src: what the files of the HTTP layer share (http_api.cpp,
// http_routes.cpp, http_requests.cpp, http_responses.cpp, http_sse.cpp, http_files.cpp,
// http_metrics.cpp, http_tls.cpp): a request's context, the route table, the request and
// response helpers, and HttpApi::Impl.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "swarm/server/api_error.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/service.hpp"
#include "swarm/util/version.hpp"
// httplib.h after everything else: the <resolv.h> it includes defines a macro `_res`, a
// parameter name in Eigen's headers (which the swarm headers include).
#include <httplib.h>

namespace swarm::server {

namespace http_detail {

using nlohmann::json;

// http_tls.cpp
std::unique_ptr<httplib::Server> MakeServer(const HttpOptions& opt);

inline constexpr std::array<double, 12> kLatencyBuckets_s{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                          0.05,   0.1,   0.25,   0.5,   1.0,  2.5};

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
  std::string path;  ///< the path template, as docs/openapi.json documents it (GET /api/v1 lists them)
  std::string name;  ///< the metrics label (the path template, but one label for /metrics and /api/v1/metrics)
  bool mutating = false;
  std::function<void(Ctx&)> fn;
};

// http_responses.cpp
void SendJson(httplib::Response& res, int status, const json& j);
void SendError(httplib::Response& res, const ApiError& e);
std::string CodeForStatus(int status);

// http_requests.cpp
void AllowParams(const httplib::Request& req, std::initializer_list<std::string_view> allowed);
std::int64_t IntParam(const httplib::Request& req, const std::string& name, std::int64_t def, std::int64_t lo,
                      std::int64_t hi);
double NumParam(const httplib::Request& req, const std::string& name, double def, double lo, double hi);
std::optional<std::uint64_t> LastEventId(const httplib::Request& req);

}  // namespace http_detail

struct HttpApi::Impl {
  MissionService& svc;
  HttpOptions opt;
  std::unique_ptr<httplib::Server> owned_server;  ///< an httplib::SSLServer with TLS
  httplib::Server& server;
  std::vector<http_detail::Route> routes;
  int port = -1;
  std::atomic<bool> stopping{false};
  std::atomic<bool> in_run{false};    ///< Run() was called (HttpApi::Stop)
  std::atomic<bool> run_done{false};  ///< and returned
  std::atomic<int> sse_clients{0};
  std::atomic<std::uint64_t> sse_sessions{0};
  std::mutex stats_mu;
  std::map<std::string, http_detail::RouteStats> stats;

  Impl(MissionService& s, HttpOptions o)
      : svc(s), opt(std::move(o)), owned_server(http_detail::MakeServer(opt)), server(*owned_server) {}

  void Setup();
  void AddRoutes();
  void Dispatch(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader* reader);
  void CheckAuth(const httplib::Request& req) const;
  void Record(const std::string& route, const std::string& method, int code, double seconds);
  std::string MetricsText();
  void ServeStatic(http_detail::Ctx& c);
  void ServeTelemetry(http_detail::Ctx& c, bool mission);
  void ServeLog(http_detail::Ctx& c);
};

}  // namespace swarm::server
