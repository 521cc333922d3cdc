// The HTTP layer: request statistics and GET /metrics (the service's metrics, then its own).
#include <sstream>

#include "http_internal.hpp"
#include "prometheus_writer.hpp"
#include "swarm/server/http_api.hpp"

namespace swarm::server {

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
  prometheus::Writer w(o);
  w.Metric("swarm_sse_clients", "gauge", "Connected Server-Sent-Events clients.", sse_clients.load());
  w.Metric("swarm_sse_sessions_total", "counter", "SSE sessions opened since the server started.", sse_sessions.load());
  std::lock_guard<std::mutex> lock(stats_mu);
  w.Family("swarm_http_requests_total", "counter", "HTTP requests by route, method and status code.");
  for (const auto& [route, s] : stats) {
    for (const auto& [mc, n] : s.by_method_code) {
      w.Sample("swarm_http_requests_total",
               prometheus::Label("route", route) + "," + prometheus::Label("method", mc.first) + "," +
                   prometheus::Label("code", mc.second),
               n);
    }
  }
  w.Family("swarm_http_request_duration_seconds", "histogram",
           "Time to handle a request (SSE: until streaming starts).");
  for (const auto& [route, s] : stats) {
    const std::string r = prometheus::Label("route", route);
    for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
      w.Sample("swarm_http_request_duration_seconds_bucket", r + "," + prometheus::Label("le", kLatencyBuckets_s[i]),
               s.buckets[i]);
    }
    w.Sample("swarm_http_request_duration_seconds_bucket", r + "," + prometheus::Label("le", "+Inf"), s.count);
    w.Sample("swarm_http_request_duration_seconds_sum", r, s.sum_s);
    w.Sample("swarm_http_request_duration_seconds_count", r, s.count);
  }
  return o.str();
}

}  // namespace swarm::server
