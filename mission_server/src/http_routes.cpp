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

namespace {

// A JSON body (Content-Type application/json) within the size limit: else 415 or 413.
void RequireJsonBody(const Ctx& c, const std::string& what, std::size_t max_body_bytes) {
  const std::string ct = c.req.get_header_value("Content-Type");
  std::string media = ct.substr(0, ct.find(';'));
  media.erase(media.find_last_not_of(" \t") + 1);
  std::transform(media.begin(), media.end(), media.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (media != "application/json") {
    throw ApiError(415, "unsupported_media_type",
                   "the body must be " + what + " with Content-Type: application/json" +
                       (ct.empty() ? std::string(" (no Content-Type given)") : ", found \"" + ct + "\""),
                   "header.Content-Type");
  }
  if (c.body_too_large) {
    throw ApiError(413, "payload_too_large", "the body is larger than " + std::to_string(max_body_bytes) + " bytes",
                   "");
  }
}

}  // namespace

void HttpApi::Impl::AddRoutes() {
  // The one route table: Dispatch matches requests against it, GET /api/v1 lists its
  // paths, and tests/server/test_openapi.mjs checks those against docs/openapi.json.
  auto add = [this](std::string method, std::string re, std::string path, bool mutating, std::function<void(Ctx&)> f,
                    std::string label = "") {
    if (label.empty()) label = path;
    routes.push_back({std::move(method), std::regex(re), std::move(path), std::move(label), mutating, std::move(f)});
  };
  const std::string id = "(m-[0-9]{6,18})";
  add("GET", "/api/v1/?", "/api/v1", false, [this](Ctx& c) {
    AllowParams(c.req, {});
    json endpoints = json::array();
    for (const Route& r : routes) {
      const std::string e = r.method + " " + r.path;
      if (std::find(endpoints.begin(), endpoints.end(), e) == endpoints.end()) endpoints.push_back(e);
    }
    SendJson(
        c.res, 200,
        {{"name", "swarm_server"},
         {"version", kVersion},
         {"endpoints", endpoints},
         {"openapi", "/api/v1/openapi.json"},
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
  add("GET", "/api/v1/openapi.json", "/api/v1/openapi.json", false, [](Ctx& c) {
    AllowParams(c.req, {});
    c.res.status = 200;
    c.res.set_content(OpenApiJson(), "application/json");
  });
  add("POST", "/api/v1/missions", "/api/v1/missions", true, [this](Ctx& c) {
    AllowParams(c.req, {});
    RequireJsonBody(c, "a JSON mission", opt.max_body_bytes);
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
  add("POST", "/api/v1/missions/" + id + "/formation", "/api/v1/missions/{id}/formation", true, [this](Ctx& c) {
    AllowParams(c.req, {});
    RequireJsonBody(c, "a JSON formation change", opt.max_body_bytes);
    SendJson(c.res, 202, svc.ChangeFormation(c.m[1].str(), c.body));
  });
  add("GET", "/api/v1/missions/" + id + "/telemetry", "/api/v1/missions/{id}/telemetry", false,
      [this](Ctx& c) { ServeTelemetry(c, true); });
  add("GET", "/api/v1/missions/" + id + "/log", "/api/v1/missions/{id}/log", false, [this](Ctx& c) { ServeLog(c); });
  // A malformed mission id is an unknown mission (not an unknown route).
  for (const std::string suffix : {"", "/abort", "/formation", "/telemetry", "/log"}) {
    const bool post = suffix == "/abort" || suffix == "/formation";
    add(post ? "POST" : "GET", "/api/v1/missions/([^/]+)" + suffix, "/api/v1/missions/{id}" + suffix, post, [](Ctx& c) {
      throw ApiError(404, "not_found", "no mission with id '" + c.m[1].str() + "' (ids look like m-000001)", "url.id");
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
  add("GET", "/api/v1/metrics", "/api/v1/metrics", false, metrics, "/metrics");
}

}  // namespace swarm::server
