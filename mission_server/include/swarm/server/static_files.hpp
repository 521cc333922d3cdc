// The web UI's files (web/dist) served at "/": path resolution that cannot leave the root,
// and content types.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace swarm::server {

/// The file for a URL path under root ("/" and directories: index.html), or nullopt if there
/// is none or the path would leave the root (.., symlinks out of it).
std::optional<std::filesystem::path> ResolveStatic(const std::filesystem::path& root, std::string_view url_path);
/// Content type by extension ("application/octet-stream" if unknown).
std::string_view ContentTypeOf(const std::filesystem::path& file);
/// The page served at "/" when no web UI is installed: where the API and the docs are.
std::string FallbackIndexHtml(std::string_view version);

}  // namespace swarm::server
