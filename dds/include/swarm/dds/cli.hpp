// The DDS participant flags that swarm_agent, swarm_ctl and swarm_server share (CLI11), and
// the security files they name. Header-only: only the executables link CLI11.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "swarm/dds/participant.hpp"

namespace swarm::dds {

/// Parses the command line. Returns nothing to go on, or the exit code after CLI11 printed
/// what it was asked or what is wrong: 0 for --help and --version, 2 for a bad flag.
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  return std::nullopt;
}

/// What the flags fill in besides ParticipantOptions: the DDS Security directory and identity.
struct SecurityFlags {
  std::string dir;       ///< --security-dir; empty: no DDS Security
  std::string identity;  ///< --security-identity; its default is the caller's
};

/// --domain, --profile, --discovery-server, --discovery-server-id, --security-dir and
/// --security-identity (docs/agents.md, docs/security.md). identity_help ends the help text
/// of --security-identity (e.g. "default: agent<id>").
inline void AddParticipantFlags(CLI::App& app, ParticipantOptions& dds, SecurityFlags& sec,
                                const std::string& identity_help = "") {
  app.add_option("--domain", dds.domain_id, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--profile", dds.profile_file, "Fast DDS XML profiles file (dds/profiles/*.xml)")
      ->check(CLI::ExistingFile);
  app.add_option("--discovery-server", dds.discovery_server,
                 "HOST:PORT of a Fast DDS Discovery Server (fastdds discovery -i ID -l HOST -p PORT)");
  app.add_option("--discovery-server-id", dds.discovery_server_id, "the discovery server's id (-i)")
      ->check(CLI::Range(0, 255))
      ->capture_default_str();
  auto* dir = app.add_option("--security-dir", sec.dir,
                             "DDS Security: a PKI directory made by scripts/make_pki.sh (docs/security.md)")
                  ->check(CLI::ExistingDirectory);
  auto* id = app.add_option("--security-identity", sec.identity,
                            "identity in --security-dir" + (identity_help.empty() ? "" : " (" + identity_help + ")"))
                 ->needs(dir);
  if (!sec.identity.empty()) id->capture_default_str();
}

/// dds.security from the flags (nothing without --security-dir); `identity` when the flag
/// gave none.
inline void ApplySecurityFlags(const SecurityFlags& sec, ParticipantOptions& dds, const std::string& identity = "") {
  if (!sec.dir.empty()) dds.security = SecurityFilesIn(sec.dir, sec.identity.empty() ? identity : sec.identity);
}

}  // namespace swarm::dds
