// DDS Security files (docs/security.md): where an identity's files are, and the checks made
// of them before Fast DDS loads them (security.cpp, OpenSSL).
#pragma once

#include <string>

namespace swarm::dds {

/// DDS Security (docs/security.md): the files of one identity, as scripts/make_pki.sh lays
/// them out. Plain paths (not file:// URIs).
struct SecurityFiles {
  std::string identity_ca;           ///< CA that signs every identity certificate
  std::string identity_certificate;  ///< this participant's certificate (PEM)
  std::string private_key;           ///< its private key (PEM)
  std::string permissions_ca;        ///< CA that signs governance and permissions
  std::string governance;            ///< signed domain governance (S/MIME)
  std::string permissions;           ///< signed permissions of this identity (S/MIME)
};

/// The files of `identity` (agent<N>, server, ctl) in a directory made by scripts/make_pki.sh:
/// DIR/ca_cert.pem, DIR/governance.p7s, DIR/<identity>/{cert.pem,key.pem,permissions.p7s}.
/// Only builds the paths; the participant checks them.
SecurityFiles SecurityFilesIn(const std::string& dir, const std::string& identity);
/// The identity name of agent `id` in a make_pki.sh directory: "agent<id>".
std::string AgentIdentity(int agent_id);
/// Checks that every file exists and is what it should be (certificates and key parse, the key
/// belongs to the certificate, the certificate is signed by the identity CA, the documents are
/// signed by the permissions CA). Throws DdsError naming the file and what is wrong.
void CheckSecurityFiles(const SecurityFiles& f);

}  // namespace swarm::dds
