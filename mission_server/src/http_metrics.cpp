// The HTTP layer: request statistics and GET /metrics (the service's metrics, then its own).
#include "swarm/server/http_api.hpp"

#include <sstream>

#include "http_internal.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace http_detail;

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

}  // namespace swarm::server
