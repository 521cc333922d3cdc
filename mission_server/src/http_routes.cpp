// The HTTP layer: the route table (docs/api.md).
#include <algorithm>
#include <cctype>

#include "http_internal.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/schema.hpp"

namespace swarm::server {

using nlohmann::json;
using namespace http_detail;

// ---- routing -----------------------------------------------------------------------------

void HttpApi::Impl::AddRoutes() {
  auto add = [this](std::string method, std::string re, std::string name, bool mutating, std::function<void(Ctx&)> f) {
    routes.push_back({std::move(method), std::regex(re), std::move(name), mutating, std::move(f)});
  };
  const std::string id = "(m-[0-9]{6,18})";
  add("GET", "/api/v1/?", "/api/v1", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    SendJson(
        c.res, 200,
        {{"name", "swarm_server"},
         {"version", SWARM_VERSION},
         {"endpoints",
          {"POST /api/v1/missions", "GET /api/v1/missions?status=&limit=&offset=", "GET /api/v1/missions/{id}",
           "POST /api/v1/missions/{id}/abort", "GET /api/v1/missions/{id}/telemetry?speed=",
           "GET /api/v1/missions/{id}/log?format=protobuf|csv|mcap", "GET /api/v1/agents", "GET /api/v1/telemetry",
           "GET /api/v1/health", "GET /api/v1/schema/mission", "GET /metrics"}},
         {"auth", opt.token.empty() ? "none" : (opt.auth_reads ? "bearer (all endpoints)" : "bearer (mutating)")}});
  });
  add("GET", "/api/v1/health", "/api/v1/health", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    json h = svc.Health();
    h["http"] = {{"port", port},
                 {"sse_clients", sse_clients.load()},
                 {"auth", !opt.token.empty()},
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
                       "interrupted, found \"" +
                           v + "\"",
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
          throw ApiError(404, "not_found", "no mission with id '" + c.m[1].str() + "' (ids look like m-000001)",
                         "url.id");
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

}  // namespace swarm::server
