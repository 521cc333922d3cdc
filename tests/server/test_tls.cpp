// swarm_server over HTTPS (--tls-cert/--tls-key): a real server process with a throwaway
// self-signed certificate made by the test with the openssl command, real clients
// (httplib::SSLClient verifying the certificate, and curl --cacert as docs/server.md shows),
// plain HTTP to the TLS port refused, and bad certificate or key files refused at start-up
// with exit code 2 and a message naming the file. No DDS (--no-dds): this is the HTTP layer.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

/// A self-signed P-256 certificate for 127.0.0.1 and localhost, valid for a day.
struct TestCert {
  std::string cert, key;
};

TestCert MakeCert(const std::string& dir, const std::string& name) {
  TestCert c{dir + "/" + name + ".crt", dir + "/" + name + ".key"};
  const std::string cmd =
      "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 1 "
      "-subj /CN=swarm-test -addext subjectAltName=IP:127.0.0.1,DNS:localhost -keyout '" +
      c.key + "' -out '" + c.cert + "' >'" + dir + "/openssl-" + name + ".log' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error("openssl failed: " + ReadText(dir + "/openssl-" + name + ".log"));
  return c;
}

std::unique_ptr<httplib::SSLClient> TlsClient(int port, const std::string& ca_file) {
  auto c = std::make_unique<httplib::SSLClient>("127.0.0.1", port);
  c->set_ca_cert_path(ca_file.c_str());
  c->enable_server_certificate_verification(true);
  c->set_connection_timeout(5, 0);
  c->set_read_timeout(10, 0);
  return c;
}

/// Runs swarm_server with these arguments until it exits; its exit code and output.
std::pair<int, std::string> RunToExit(const std::string& dir, const std::string& tag, std::vector<std::string> args) {
  std::vector<std::string> argv = {
      Bin("mission_server/swarm_server"), "--port", "0", "--no-dds", "--data-dir", dir + "/data-" + tag};
  argv.insert(argv.end(), args.begin(), args.end());
  Proc p(argv, dir + "/" + tag + ".log");
  const int rc = p.Wait(20.0);
  return {rc, ReadText(dir + "/" + tag + ".log")};
}

TEST(ServerTls, HealthSseAndAuthOverHttpsAndPlainHttpIsRefused) {
  const std::string dir = TestDir("tls_ok");
  const TestCert cert = MakeCert(dir, "server");
  Server s(dir, 0, {"--no-dds", "--tls-cert", cert.cert, "--tls-key", cert.key, "--token", "s3cret"});
  auto c = TlsClient(s.port(), cert.cert);

  auto r = ToReply(c->Get("/api/v1/health"));
  ASSERT_EQ(r.status, 200) << "SSL error " << static_cast<int>(c->get_openssl_verify_result());
  EXPECT_EQ(r.body["http"]["tls"], true);
  EXPECT_EQ(r.body["http"]["port"], s.port());
  // The start-up line names the https:// address.
  EXPECT_NE(ReadText(s.log()).find("listening on https://127.0.0.1:" + std::to_string(s.port())), std::string::npos)
      << ReadText(s.log());

  // Token auth is unchanged over TLS.
  r = ToReply(c->Post("/api/v1/missions", ReadText(Src("missions/paper_mission1.json")), "application/json"));
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(r.body["error"]["code"], "missing_token");
  r = ToReply(
      c->Post("/api/v1/missions", Bearer("s3cret"), ReadText(Src("missions/paper_mission1.json")), "application/json"));
  EXPECT_EQ(r.status, 409) << r.text;  // authorized; no agents (--no-dds)
  EXPECT_EQ(r.body["error"]["code"], "agents_unavailable");

  // SSE over TLS: the live stream's batches arrive (25 Hz, no agents).
  {
    httplib::SSLClient sse("127.0.0.1", s.port());
    sse.set_ca_cert_path(cert.cert.c_str());
    sse.enable_server_certificate_verification(true);
    sse.set_read_timeout(10, 0);
    int batches = 0;
    SseParser parser([&](const SseEvent& e) {
      if (e.event == "telemetry") ++batches;
      return batches < 10;
    });
    int status = -1;
    sse.Get(
        "/api/v1/telemetry", httplib::Headers{},
        [&](const httplib::Response& res) {
          status = res.status;
          return true;
        },
        [&](const char* d, std::size_t n) { return parser.Feed(d, n); });
    EXPECT_EQ(status, 200);
    EXPECT_EQ(batches, 10);
  }

  // curl, as docs/server.md shows it.
  const std::string curl_out = dir + "/curl.json";
  const std::string curl = "curl -sS --max-time 10 --cacert '" + cert.cert + "' -o '" + curl_out +
                           "' https://127.0.0.1:" + std::to_string(s.port()) + "/api/v1/health";
  EXPECT_EQ(std::system(curl.c_str()), 0) << curl;
  EXPECT_NE(ReadText(curl_out).find("\"tls\":true"), std::string::npos) << ReadText(curl_out);

  // A client that does not trust the certificate gets no answer.
  {
    httplib::SSLClient untrusting("127.0.0.1", s.port());
    untrusting.enable_server_certificate_verification(true);
    untrusting.set_ca_cert_path(MakeCert(dir, "other").cert.c_str());
    untrusting.set_connection_timeout(5, 0);
    const auto res = untrusting.Get("/api/v1/health");
    EXPECT_FALSE(res) << "status " << (res ? res->status : -1);
  }

  // Plain HTTP to the TLS port: no HTTP response.
  {
    auto plain = s.Client(5.0);
    const auto res = plain->Get("/api/v1/health");
    EXPECT_FALSE(res) << "status " << (res ? res->status : -1);
    EXPECT_NE(std::system(("curl -sS --max-time 5 -o /dev/null http://127.0.0.1:" + std::to_string(s.port()) +
                           "/api/v1/health 2>/dev/null")
                              .c_str()),
              0);
  }
  // ... and the server still serves TLS clients after it.
  r = ToReply(c->Get("/api/v1/health"));
  EXPECT_EQ(r.status, 200);
  EXPECT_TRUE(s.Running());
  EXPECT_EQ(s.Stop(), 0);
}

TEST(ServerTls, BadCertificateOrKeyFilesStopTheStartWithExitCode2AndNameTheFile) {
  const std::string dir = TestDir("tls_bad");
  const TestCert good = MakeCert(dir, "good");
  const TestCert other = MakeCert(dir, "other");
  const std::string missing = dir + "/no-such.crt";
  const std::string garbage = dir + "/garbage.pem";
  std::ofstream(garbage) << "this is not a certificate\n";

  struct Case {
    std::string tag;
    std::vector<std::string> args;
    std::string expect;  ///< in the output
  };
  const std::vector<Case> cases = {
      {"missing_cert", {"--tls-cert", missing, "--tls-key", good.key}, "cannot read --tls-cert " + missing},
      {"missing_key",
       {"--tls-cert", good.cert, "--tls-key", dir + "/no-such.key"},
       "cannot read --tls-key " + dir + "/no-such.key"},
      {"garbage_cert",
       {"--tls-cert", garbage, "--tls-key", good.key},
       "--tls-cert " + garbage + " is not a PEM certificate"},
      {"garbage_key", {"--tls-cert", good.cert, "--tls-key", garbage}, "--tls-key " + garbage + " is not"},
      {"key_of_another_cert",
       {"--tls-cert", good.cert, "--tls-key", other.key},
       "--tls-key " + other.key + " is not the private key of the certificate " + good.cert},
      {"cert_without_key", {"--tls-cert", good.cert}, "--tls-cert and --tls-key go together"},
      {"key_without_cert", {"--tls-key", good.key}, "--tls-cert and --tls-key go together"},
      // TLS does not replace the token: a non-loopback bind still needs one.
      {"no_token_off_loopback",
       {"--tls-cert", good.cert, "--tls-key", good.key, "--bind", "0.0.0.0"},
       "refusing to listen on 0.0.0.0 without a token"},
  };
  for (const Case& k : cases) {
    const auto [rc, out] = RunToExit(dir, k.tag, k.args);
    EXPECT_EQ(rc, 2) << k.tag << ": " << out;
    EXPECT_NE(out.find(k.expect), std::string::npos) << k.tag << ": " << out;
    EXPECT_EQ(out.find("listening on"), std::string::npos) << k.tag << ": " << out;
  }
}

}  // namespace
}  // namespace swarm::servertest
