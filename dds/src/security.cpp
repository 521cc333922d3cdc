// DDS Security file checks (docs/security.md): the same checks Fast DDS makes of an
// identity's files, made first with OpenSSL so that a bad file is an error that names it.
#include "swarm/dds/security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <filesystem>
#include <memory>
#include <string_view>

#include "swarm/dds/error.hpp"

namespace swarm::dds {
namespace {

template <typename T, void (*Free)(T*)>
struct OsslDeleter {
  void operator()(T* p) const { Free(p); }
};
using BioPtr = std::unique_ptr<BIO, OsslDeleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, OsslDeleter<X509, X509_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, OsslDeleter<EVP_PKEY, EVP_PKEY_free>>;
using StorePtr = std::unique_ptr<X509_STORE, OsslDeleter<X509_STORE, X509_STORE_free>>;
using StoreCtxPtr = std::unique_ptr<X509_STORE_CTX, OsslDeleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7Ptr = std::unique_ptr<PKCS7, OsslDeleter<PKCS7, PKCS7_free>>;

std::string OpenSslError() {
  const unsigned long e = ERR_get_error();
  ERR_clear_error();
  if (e == 0) return "";
  char buf[256] = {};
  ERR_error_string_n(e, buf, sizeof buf);
  return std::string(": ") + buf;
}

[[noreturn]] void SecurityFileError(std::string_view what, const std::string& path, std::string_view problem) {
  throw DdsError("DDS Security: " + std::string(what) + " '" + path + "' " + std::string(problem));
}

BioPtr OpenFile(std::string_view what, const std::string& path) {
  std::error_code ec;
  if (path.empty()) throw DdsError("DDS Security: no " + std::string(what) + " file given");
  if (!std::filesystem::exists(path, ec)) SecurityFileError(what, path, "does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) SecurityFileError(what, path, "is not a regular file");
  BioPtr bio(BIO_new_file(path.c_str(), "r"));
  if (!bio) SecurityFileError(what, path, "cannot be read" + OpenSslError());
  return bio;
}

X509Ptr ReadCert(std::string_view what, const std::string& path) {
  auto bio = OpenFile(what, path);
  X509Ptr c(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!c) SecurityFileError(what, path, "is not a PEM X.509 certificate" + OpenSslError());
  return c;
}

StorePtr StoreOf(X509* ca) {
  StorePtr store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1) throw DdsError("DDS Security: OpenSSL" + OpenSslError());
  return store;
}

void CheckSigned(std::string_view what, const std::string& path, X509* ca, const std::string& ca_path) {
  auto bio = OpenFile(what, path);
  BIO* content = nullptr;
  Pkcs7Ptr p7(SMIME_read_PKCS7(bio.get(), &content));
  BioPtr content_owner(content);
  if (!p7) SecurityFileError(what, path, "is not an S/MIME signed document" + OpenSslError());
  auto store = StoreOf(ca);
  BioPtr out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content, out.get(), PKCS7_TEXT) != 1) {
    SecurityFileError(what, path, "is not signed by the permissions CA '" + ca_path + "'" + OpenSslError());
  }
}

}  // namespace

SecurityFiles SecurityFilesIn(const std::string& dir, const std::string& identity) {
  const std::filesystem::path d = std::filesystem::absolute(dir);
  const std::filesystem::path id = d / identity;
  SecurityFiles f;
  f.identity_ca = (d / "ca_cert.pem").string();
  f.permissions_ca = f.identity_ca;
  f.governance = (d / "governance.p7s").string();
  f.identity_certificate = (id / "cert.pem").string();
  f.private_key = (id / "key.pem").string();
  f.permissions = (id / "permissions.p7s").string();
  return f;
}

std::string AgentIdentity(int agent_id) { return "agent" + std::to_string(agent_id); }

void CheckSecurityFiles(const SecurityFiles& f) {
  const auto ca = ReadCert("identity CA certificate", f.identity_ca);
  const auto cert = ReadCert("identity certificate", f.identity_certificate);
  {
    auto bio = OpenFile("private key", f.private_key);
    KeyPtr key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) SecurityFileError("private key", f.private_key, "is not an unencrypted PEM private key" + OpenSslError());
    if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      SecurityFileError("private key", f.private_key,
                        "does not belong to the certificate '" + f.identity_certificate + "'");
    }
  }
  {
    auto store = StoreOf(ca.get());
    StoreCtxPtr ctx(X509_STORE_CTX_new());
    if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1) {
      throw DdsError("DDS Security: OpenSSL" + OpenSslError());
    }
    if (X509_verify_cert(ctx.get()) != 1) {
      const std::string why = X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get()));
      ERR_clear_error();
      SecurityFileError("identity certificate", f.identity_certificate,
                        "is not valid under the identity CA '" + f.identity_ca + "' (" + why + ")");
    }
  }
  const auto pca = ReadCert("permissions CA certificate", f.permissions_ca);
  CheckSigned("governance", f.governance, pca.get(), f.permissions_ca);
  CheckSigned("permissions", f.permissions, pca.get(), f.permissions_ca);
}

}  // namespace swarm::dds
