// The HTTP layer: the TLS certificate checks (CheckTlsFiles) and the HTTPS server.
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "http_internal.hpp"
#include "swarm/server/http_api.hpp"

namespace swarm::server {

namespace {

/// The oldest OpenSSL error on this thread's queue, as text (and clears the queue).
std::string OpenSslError() {
  const unsigned long e = ERR_get_error();  // NOLINT(google-runtime-int): OpenSSL's type
  ERR_clear_error();
  if (e == 0) return "no OpenSSL error";
  std::array<char, 256> buf{};
  ERR_error_string_n(e, buf.data(), buf.size());
  return buf.data();
}

/// Opens a file for reading, or says why not.
std::string OpenForReading(const std::string& what, const std::string& path, FILE** f) {
  *f = std::fopen(path.c_str(), "rb");
  if (*f == nullptr) return "cannot read " + what + " " + path + ": " + std::strerror(errno);
  return "";
}

}  // namespace

std::string CheckTlsFiles(const std::string& cert_file, const std::string& key_file) {
  if (cert_file.empty() != key_file.empty()) {
    return "--tls-cert and --tls-key go together: give both (HTTPS) or neither (HTTP)";
  }
  if (cert_file.empty()) return "";
  FILE* f = nullptr;
  if (std::string err = OpenForReading("--tls-cert", cert_file, &f); !err.empty()) return err;
  ERR_clear_error();
  X509* cert = PEM_read_X509(f, nullptr, nullptr, nullptr);
  std::fclose(f);
  if (cert == nullptr) {
    return "--tls-cert " + cert_file + " is not a PEM certificate (" + OpenSslError() + ")";
  }
  if (std::string err = OpenForReading("--tls-key", key_file, &f); !err.empty()) {
    X509_free(cert);
    return err;
  }
  EVP_PKEY* key = PEM_read_PrivateKey(f, nullptr, nullptr, nullptr);
  std::fclose(f);
  if (key == nullptr) {
    X509_free(cert);
    return "--tls-key " + key_file + " is not an unencrypted PEM private key (" + OpenSslError() + ")";
  }
  const bool match = X509_check_private_key(cert, key) == 1;
  ERR_clear_error();
  EVP_PKEY_free(key);
  X509_free(cert);
  if (!match) return "--tls-key " + key_file + " is not the private key of the certificate " + cert_file;
  return "";
}

namespace http_detail {

/// Plain HTTP, or HTTPS with the options' certificate and key (checked by CheckTlsFiles).
std::unique_ptr<httplib::Server> MakeServer(const HttpOptions& opt) {
  if (opt.tls_cert.empty() && opt.tls_key.empty()) return std::make_unique<httplib::Server>();
  if (const std::string err = CheckTlsFiles(opt.tls_cert, opt.tls_key); !err.empty()) throw std::runtime_error(err);
  auto s = std::make_unique<httplib::SSLServer>(opt.tls_cert.c_str(), opt.tls_key.c_str());
  if (!s->is_valid()) {
    throw std::runtime_error("TLS: cannot use the certificate " + opt.tls_cert + " with the key " + opt.tls_key + " (" +
                             OpenSslError() + ")");
  }
  // TLS 1.2 at least (cpp-httplib 0.11 allows 1.1).
  SSL_CTX_set_min_proto_version(s->ssl_context(), TLS1_2_VERSION);
  return s;
}

}  // namespace http_detail

}  // namespace swarm::server
