// The HTTP layer: checking requests: query parameters, Last-Event-ID, the bearer token.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>

#include "http_internal.hpp"
#include "swarm/server/http_api.hpp"

namespace swarm::server {

using namespace http_detail;

namespace {

bool ConstantTimeEqual(std::string_view a, std::string_view b) {
  unsigned diff = a.size() == b.size() ? 0U : 1U;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned>(static_cast<unsigned char>(a[i]) ^
                                  static_cast<unsigned char>(b.empty() ? 0 : b[i % b.size()]));
  }
  return diff == 0;
}

}  // namespace

namespace http_detail {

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

}  // namespace http_detail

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

}  // namespace swarm::server
