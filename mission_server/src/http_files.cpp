// The HTTP layer: flight log downloads (protobuf, CSV or MCAP) and the web UI's static files.
#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "http_internal.hpp"
#include "swarm/flightlog/csv.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/flightlog/mcap_export.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/static_files.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using namespace http_detail;

// ---- log download ----------------------------------------------------------------------

namespace {

/// The registry's mission record and status history as MCAP metadata, and its start time.
flightlog::McapExportOptions McapOptionsOf(const MissionRecord& rec, const std::vector<StatusChange>& history) {
  flightlog::McapExportOptions o;
  o.library = std::string("swarm_server ") + kVersion;
  if (rec.start_ns > 0) o.start_unix_ns = rec.start_ns;
  o.metadata.push_back({"swarm.mission",
                        {{"id", rec.id},
                         {"name", rec.name},
                         {"status", std::string(ToString(rec.status))},
                         {"reason", rec.reason},
                         {"dds_mission_id", std::to_string(rec.dds_mission_id)},
                         {"created_ns", std::to_string(rec.created_ns)},
                         {"start_ns", std::to_string(rec.start_ns)},
                         {"ended_ns", std::to_string(rec.ended_ns)},
                         {"metrics_json", rec.metrics_json},
                         {"revision", std::to_string(rec.revision)}}});
  flightlog::mcap::StringMap changes;
  for (std::size_t i = 0; i < history.size(); ++i) {
    char key[24];
    std::snprintf(key, sizeof key, "%06zu", i);
    changes[key] =
        json{{"status", ToString(history[i].status)}, {"at_ns", history[i].at_ns}, {"reason", history[i].reason}}
            .dump();
  }
  o.metadata.push_back({"swarm.status_history", std::move(changes)});
  return o;
}

}  // namespace

void HttpApi::Impl::ServeLog(Ctx& c) {
  AllowParams(c.req, {"format"});
  const std::string id = c.m[1].str();
  const std::string format = c.req.has_param("format") ? c.req.get_param_value("format") : "protobuf";
  if (format != "protobuf" && format != "csv" && format != "mcap") {
    throw ApiError(400, "invalid_parameter",
                   "query parameter format: expected \"protobuf\", \"csv\" or \"mcap\", found \"" + format + "\"",
                   "query.format");
  }
  const fs::path log = svc.LogFile(id);
  if (format == "csv" || format == "mcap") {
    // Into memory, not streamed: the status (500 for a corrupt log) and X-Swarm-Log-Truncated
    // are known only once the whole log is read.
    std::ostringstream body;
    bool truncated = false;
    try {
      if (format == "csv") {
        flightlog::Reader reader(log);
        flightlog::WriteCsv(reader, body);
        truncated = reader.truncated();
      } else {
        const std::optional<MissionRecord> rec = svc.registry().Get(id);
        const auto mcap = rec ? McapOptionsOf(*rec, svc.registry().History(id)) : flightlog::McapExportOptions{};
        truncated = flightlog::WriteMcap(log, body, mcap).truncated;
      }
    } catch (const std::exception& e) {
      svc.LogFile(id);  // pruned (410) since it was looked up: say so, not 500
      throw ApiError(500, "corrupt_flight_log", std::string("cannot read the flight log: ") + e.what(), "url.id");
    }
    c.res.status = 200;
    c.res.set_header("Content-Disposition", "attachment; filename=\"" + id + "." + format + "\"");
    c.res.set_header("X-Swarm-Log-Truncated", truncated ? "true" : "false");
    c.res.set_content(body.str(), format == "csv" ? "text/csv; charset=utf-8" : "application/x-mcap");
    return;
  }
  std::error_code ec;
  const auto size = static_cast<std::size_t>(fs::file_size(log, ec));
  auto in = std::make_shared<std::ifstream>(log, std::ios::binary);
  if (ec || !*in) {
    svc.LogFile(id);  // pruned (410) since it was looked up: say so, not 500
    throw ApiError(500, "internal",
                   ec ? "cannot stat the flight log: " + ec.message() : std::string("cannot open the flight log"),
                   "url.id");
  }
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
    c.res.set_content(FallbackIndexHtml(kVersion), "text/html; charset=utf-8");
    return;
  }
  throw ApiError(404, "not_found", "no such path: " + path, "url");
}

}  // namespace swarm::server
