// The HTTP layer: the JSON responses and the one error shape.
#include "http_internal.hpp"
#include "swarm/server/http_api.hpp"

namespace swarm::server {

using nlohmann::json;

namespace http_detail {

void SendJson(httplib::Response& res, int status, const json& j) {
  res.status = status;
  // Invalid UTF-8 from the request (a path, a query value, a header echoed in an error
  // message) becomes U+FFFD: a strict dump throws, and the error reply turned into a 500.
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n", "application/json");
}

void SendError(httplib::Response& res, const ApiError& e) {
  SendJson(res, e.status(), e.Body());
  if (e.status() == 401) res.set_header("WWW-Authenticate", "Bearer realm=\"swarm\"");
}

std::string CodeForStatus(int status) {
  switch (status) {
    case 400:
      return "bad_request";
    case 401:
      return "unauthorized";
    case 403:
      return "forbidden";
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
    case 408:
      return "request_timeout";
    case 413:
      return "payload_too_large";
    case 414:
      return "uri_too_long";
    case 415:
      return "unsupported_media_type";
    case 416:
      return "range_not_satisfiable";
    case 431:
      return "headers_too_large";
    case 503:
      return "unavailable";
    default:
      return status >= 500 ? "internal" : "bad_request";
  }
}

}  // namespace http_detail

}  // namespace swarm::server
