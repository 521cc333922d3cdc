// A request the API refuses: HTTP status plus the body {"error": {"code", "message", "path"}}
// (docs/api.md "Errors"). For a mission, code is core's MissionError rule and path its JSON
// pointer into the body; otherwise path names what was wrong: "query.limit",
// "header.Authorization", "url.id", "url" (unknown route or method).
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace swarm::server {

class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string code, const std::string& message, std::string path = "",
           nlohmann::json extra = nlohmann::json::object())
      : std::runtime_error(message),
        status_(status),
        code_(std::move(code)),
        path_(std::move(path)),
        extra_(std::move(extra)) {}
  [[nodiscard]] int status() const { return status_; }
  [[nodiscard]] const std::string& code() const { return code_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  /// Extra members of the "error" object (e.g. "missing_ids").
  [[nodiscard]] const nlohmann::json& extra() const { return extra_; }
  /// {"error": {"code", "message", "path", ...extra}}
  [[nodiscard]] nlohmann::json Body() const {
    nlohmann::json e = {{"code", code_}, {"message", what()}, {"path", path_}};
    for (auto it = extra_.begin(); it != extra_.end(); ++it) e[it.key()] = it.value();
    return {{"error", e}};
  }

 private:
  int status_;
  std::string code_;
  std::string path_;
  nlohmann::json extra_;
};

}  // namespace swarm::server
