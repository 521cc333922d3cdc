// The HTTP layer: flight log downloads (protobuf or CSV) and the web UI's static files.
#include <algorithm>
#include <array>
#include <fstream>
#include <sstream>

#include "http_internal.hpp"
#include "swarm/flightlog/csv.hpp"
#include "swarm/flightlog/flightlog.hpp"
#include "swarm/server/http_api.hpp"
#include "swarm/server/static_files.hpp"

namespace swarm::server {

namespace fs = std::filesystem;
using namespace http_detail;

// ---- log download ----------------------------------------------------------------------

void HttpApi::Impl::ServeLog(Ctx& c) {
  AllowParams(c.req, {"format"});
  const std::string id = c.m[1].str();
  const std::string format = c.req.has_param("format") ? c.req.get_param_value("format") : "protobuf";
  if (format != "protobuf" && format != "csv") {
    throw ApiError(400, "invalid_parameter",
                   "query parameter format: expected \"protobuf\" or \"csv\", found \"" + format + "\"",
                   "query.format");
  }
  const fs::path log = svc.LogFile(id);
  if (format == "csv") {
    // Into memory, not streamed: the status (500 for a corrupt log) and X-Swarm-Log-Truncated
    // are known only once the whole log is read.
    std::ostringstream body;
    bool truncated = false;
    try {
      flightlog::Reader reader(log);
      flightlog::WriteCsv(reader, body);
      truncated = reader.truncated();
    } catch (const std::exception& e) {
      throw ApiError(500, "corrupt_flight_log", std::string("cannot read the flight log: ") + e.what(), "url.id");
    }
    c.res.status = 200;
    c.res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".csv\"");
    c.res.set_header("X-Swarm-Log-Truncated", truncated ? "true" : "false");
    c.res.set_content(body.str(), "text/csv; charset=utf-8");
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
