// The HTTP layer: flight log downloads (protobuf or CSV) and the web UI's static files.
#include "swarm/server/http_api.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <fstream>
#include <random>
#include <sstream>

#include "http_internal.hpp"
#include "swarm/server/static_files.hpp"
#include "swarm/sim/outputs.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace http_detail;

namespace {

std::string RandomSuffix() {
  static std::atomic<std::uint64_t> n{0};
  std::random_device rd;
  return std::to_string(rd()) + "-" + std::to_string(n.fetch_add(1));
}

}  // namespace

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

}  // namespace swarm::server
