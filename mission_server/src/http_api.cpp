#include "swarm/server/http_api.hpp"

#include <arpa/inet.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "http_internal.hpp"
#include "swarm/server/time_util.hpp"

namespace swarm::server {

using namespace http_detail;

bool IsLoopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr a{};
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) return (ntohl(a.s_addr) >> 24) == 127;
  return false;
}

namespace {

constexpr std::size_t kDrainLimit = std::size_t{64} << 20;  // bodies up to this are read, then 413

}  // namespace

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
  server.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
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

bool HttpApi::Run() {
  impl_->in_run.store(true);
  // A stop asked for before the server's loop runs (a SIGTERM just after the port file was
  // written) is kept: httplib's stop() only ends a loop that already runs.
  const bool ok = impl_->stopping.load() || impl_->server.listen_after_bind();
  impl_->run_done.store(true);
  return ok;
}

void HttpApi::Stop() {
  if (!impl_) return;
  impl_->stopping.store(true);
  if (impl_->in_run.load()) {
    // Run() may be between its check of `stopping` and the loop's start: wait for either.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!impl_->server.is_running() && !impl_->run_done.load() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  if (impl_->server.is_running()) impl_->server.stop();
}

int HttpApi::port() const { return impl_->port; }

}  // namespace swarm::server
