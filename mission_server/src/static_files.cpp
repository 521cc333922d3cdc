#include "swarm/server/static_files.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <utility>

namespace swarm::server {

namespace fs = std::filesystem;

std::optional<fs::path> ResolveStatic(const fs::path& root, std::string_view url_path) {
  if (root.empty() || url_path.empty() || url_path.front() != '/') return std::nullopt;
  if (url_path.find('\0') != std::string_view::npos) return std::nullopt;
  fs::path rel;
  std::size_t i = 1;
  while (i <= url_path.size()) {
    const std::size_t j = std::min(url_path.find('/', i), url_path.size());
    const std::string_view seg = url_path.substr(i, j - i);
    if (seg == "..") return std::nullopt;
    if (!seg.empty() && seg != ".") rel /= std::string(seg);
    i = j + 1;
  }
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(root, ec);
  if (ec) return std::nullopt;
  fs::path p = base / rel;
  if (fs::is_directory(p, ec)) p /= "index.html";
  const fs::path real = fs::weakly_canonical(p, ec);
  if (ec || !fs::is_regular_file(real, ec)) return std::nullopt;
  // Still inside the root after resolving symlinks.
  const auto [bi, ri] = std::mismatch(base.begin(), base.end(), real.begin(), real.end());
  if (bi != base.end()) return std::nullopt;
  return real;
}

std::string_view ContentTypeOf(const fs::path& file) {
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 16> kTypes{{
      {".html", "text/html; charset=utf-8"},
      {".htm", "text/html; charset=utf-8"},
      {".js", "text/javascript; charset=utf-8"},
      {".mjs", "text/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json"},
      {".map", "application/json"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".jpg", "image/jpeg"},
      {".ico", "image/x-icon"},
      {".wasm", "application/wasm"},
      {".woff", "font/woff"},
      {".woff2", "font/woff2"},
      {".txt", "text/plain; charset=utf-8"},
      {".webmanifest", "application/manifest+json"},
  }};
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const auto& [e, t] : kTypes) {
    if (e == ext) return t;
  }
  return "application/octet-stream";
}

std::string FallbackIndexHtml(std::string_view version) {
  std::string v(version);
  return R"(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>swarm_server</title>
<style>body{font:15px/1.5 system-ui,sans-serif;max-width:46em;margin:3em auto;padding:0 1em}code{background:#eee;padding:0 .25em}</style>
</head><body>
<h1>swarm_server )" +
         v + R"(</h1>
<p>The web UI is not installed (no <code>web/dist</code>; see <code>--web-dir</code>). The API is here:</p>
<ul>
<li><a href="/api/v1">/api/v1</a> &mdash; index of the endpoints</li>
<li><a href="/api/v1/health">/api/v1/health</a></li>
<li><a href="/api/v1/agents">/api/v1/agents</a></li>
<li><a href="/api/v1/missions">/api/v1/missions</a></li>
<li><a href="/api/v1/schema/mission">/api/v1/schema/mission</a> &mdash; the mission JSON Schema</li>
<li><a href="/api/v1/telemetry">/api/v1/telemetry</a> &mdash; live telemetry (Server-Sent Events)</li>
<li><a href="/metrics">/metrics</a> &mdash; Prometheus</li>
</ul>
<p>Reference: <code>docs/api.md</code> and <code>docs/server.md</code> in the source tree.</p>
</body></html>
)";
}

}  // namespace swarm::server
