// The request generator of the black-box HTTP fuzz (fuzz/http_fuzz.cpp): random and mutated
// requests over raw TCP, deterministic for a seed.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace swarm_http_fuzz {

class Gen {
 public:
  Gen(std::uint64_t seed, std::vector<std::string> missions, std::string token)
      : rng_(seed), missions_(std::move(missions)), token_(std::move(token)) {}

  std::size_t Below(std::size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_); }
  bool Chance(double p) { return std::bernoulli_distribution(p)(rng_); }
  template <typename T>
  const T& Pick(const std::vector<T>& v) {
    return v[Below(v.size())];
  }

  std::string RandomBytes(std::size_t max) {
    std::string s(Below(max + 1), '\0');
    for (char& c : s) c = static_cast<char>(Below(256));
    return s;
  }

  std::string Method() {
    static const std::vector<std::string> m = {"GET",  "POST",    "PUT",     "PATCH",   "DELETE",
                                               "HEAD", "OPTIONS", "TRACE",   "CONNECT", "get",
                                               "FOO",  "",        "GET GET", "P\x01ST", std::string(300, 'G')};
    return Chance(0.85) ? Pick(std::vector<std::string>(m.begin(), m.begin() + 9)) : Pick(m);
  }

  std::string Path() {
    static const std::vector<std::string> p = {"/",
                                               "/api",
                                               "/api/",
                                               "/api/v1",
                                               "/api/v1/",
                                               "/api/v1/missions",
                                               "/api/v1/missions/",
                                               "/api/v1/missions/m-000001",
                                               "/api/v1/missions/m-000001/abort",
                                               "/api/v1/missions/m-000001/log",
                                               "/api/v1/missions/m-000001/log?format=csv",
                                               "/api/v1/missions/m-000001/telemetry",
                                               "/api/v1/missions/m-999999999999999999999",
                                               "/api/v1/missions/m-",
                                               "/api/v1/missions/%00",
                                               "/api/v1/agents",
                                               "/api/v1/telemetry",
                                               "/api/v1/health",
                                               "/api/v1/schema/mission",
                                               "/metrics",
                                               "/api/v1/metrics",
                                               "/index.html",
                                               "/favicon.ico",
                                               "/../../../../etc/passwd",
                                               "/%2e%2e/%2e%2e/etc/passwd",
                                               "/..%2f..%2f..%2fetc%2fpasswd",
                                               "/api/v1/missions/../../../etc/passwd",
                                               "/static/..%5c..%5cetc",
                                               "//etc/passwd",
                                               "/./././",
                                               "/api/v1/missions/%F0%9F%9A%80",
                                               "/api/v1/missions/\xF0\x9F\x9A\x80",
                                               "/%ff%fe%fd",
                                               "/%",
                                               "/%zz",
                                               "/%0d%0aSet-Cookie:x=1",
                                               "/api/v1/missions?limit=-1",
                                               "/api/v1/missions?limit=99999999999999999999",
                                               "/api/v1/missions?offset=abc",
                                               "/api/v1/missions?status=%00",
                                               "/api/v1/missions?status=running&status=pending",
                                               "/api/v1/missions?limit=1e309",
                                               "/api/v1/missions/m-000001/telemetry?speed=nan",
                                               "/api/v1/missions/m-000001/telemetry?speed=1e309",
                                               "/api/v1/missions/m-000001/telemetry?speed=-1",
                                               "/api/v1/missions/m-000001/log?format=" + std::string(2000, 'x'),
                                               "*",
                                               "http://127.0.0.1/api/v1/health",
                                               "api/v1/health",
                                               ""};
    std::string s = Pick(p);
    if (Chance(0.05))
      s = "/api/v1/missions/" + std::string(Pick(std::vector<std::size_t>{100, 5000, 9000, 70000}), 'a');
    if (Chance(0.05)) {
      s += "?";
      const std::size_t n = Pick(std::vector<std::size_t>{10, 1000, 3000});
      for (std::size_t i = 0; i < n; ++i) s += "k" + std::to_string(i) + "=v&";
    }
    if (Chance(0.03)) s += std::string(Pick(std::vector<std::size_t>{8000, 9000, 100000}), '/');
    return s;
  }

  // A path that tries to leave the web dir for ../secret.txt.
  std::string Traversal() {
    static const std::vector<std::string> p = {"/../secret.txt",
                                               "/../../secret.txt",
                                               "/%2e%2e/secret.txt",
                                               "/%2E%2E%2Fsecret.txt",
                                               "/..%2fsecret.txt",
                                               "/assets/../../secret.txt",
                                               "/assets/%2e%2e/%2e%2e/secret.txt",
                                               "/..\\secret.txt",
                                               "/..%5csecret.txt",
                                               "/%252e%252e/secret.txt",
                                               "//../secret.txt",
                                               "/./../secret.txt",
                                               "/assets/..%00/../secret.txt",
                                               "/....//secret.txt",
                                               "/%c0%ae%c0%ae/secret.txt",
                                               "/assets/../../../" + std::string("secret.txt"),
                                               "/web/../secret.txt",
                                               "/index.html/../../secret.txt",
                                               "/..;/secret.txt"};
    return Pick(p);
  }

  std::string Version() {
    static const std::vector<std::string> v = {"HTTP/1.1",  "HTTP/1.0", "HTTP/2.0", "HTTP/9.9",
                                               "HTTP/1.1x", "",         "http/1.1", "HTTP/"};
    return Chance(0.9) ? "HTTP/1.1" : Pick(v);
  }

  std::string Auth() {
    const std::size_t k = Below(8);
    switch (k) {
      case 0:
      case 1:
      case 2:
        return "Authorization: Bearer " + token_ + "\r\n";
      case 3:
        return "";
      case 4:
        return "Authorization: Bearer wrong\r\n";
      case 5:
        return "Authorization: Bearer\r\n";
      case 6:
        return "Authorization: Basic Zm9vOmJhcg==\r\n";
      default:
        return "Authorization: Bearer " + std::string(Pick(std::vector<std::size_t>{1, 100, 8000}), 'x') + "\r\n";
    }
  }

  // A mission body: a file from missions/, mutated more or less.
  std::string Mission() {
    std::string m = missions_.empty() ? std::string("{}") : Pick(missions_);
    const std::size_t rounds = Chance(0.3) ? 0 : 1 + Below(8);
    for (std::size_t r = 0; r < rounds; ++r) Mutate(m);
    return m;
  }

  void Mutate(std::string& m) {
    static const std::vector<std::string> tokens = {"1e999",
                                                    "-1e999",
                                                    "NaN",
                                                    "null",
                                                    "true",
                                                    "[]",
                                                    "{}",
                                                    "\"\"",
                                                    "0",
                                                    "-0",
                                                    "1e-400",
                                                    "18446744073709551616",
                                                    "\"\\ud800\"",
                                                    "\"\\u0000\"",
                                                    "\"\xff\xfe\"",
                                                    "\"\xf0\x9f\x9a\x80\"",
                                                    "[[[[[[[[[[[[[[[[[[[[",
                                                    "}}}}",
                                                    ",",
                                                    ":",
                                                    "\"version\"",
                                                    "\"slots\"",
                                                    "\"waypoints\"",
                                                    "1000000",
                                                    "-1",
                                                    "4294967296",
                                                    "\"paper\"",
                                                    "\"hover\""};
    if (m.empty()) {
      m = Pick(tokens);
      return;
    }
    const std::size_t at = Below(m.size());
    switch (Below(9)) {
      case 0:
        m[at] = static_cast<char>(Below(256));
        break;  // flip a byte
      case 1:
        m.erase(at, 1 + Below(std::min<std::size_t>(20, m.size() - at)));
        break;  // delete
      case 2:
        m.insert(at, Pick(tokens));
        break;  // insert a token
      case 3:
        m.resize(at);
        break;   // truncate
      case 4: {  // replace a number
        const auto pos = m.find_first_of("0123456789", at);
        if (pos != std::string::npos) m.replace(pos, 1, Pick(tokens));
        break;
      }
      case 5: {  // duplicate a slice (repeated keys, longer arrays)
        const std::size_t len = Below(std::min<std::size_t>(200, m.size() - at)) + 1;
        m.insert(at, m.substr(at, len));
        break;
      }
      case 6:
        m.insert(at, std::string(Below(3000), Pick(std::vector<char>{'[', '{', ' ', '"', '\\'})));
        break;
      case 7:
        m = Pick(missions_.empty() ? tokens : missions_);
        break;
      default: {  // splice two missions
        const std::string& o = missions_.empty() ? m : Pick(missions_);
        m = m.substr(0, at) + o.substr(Below(o.size()));
        break;
      }
    }
  }

  std::string Body() {
    switch (Below(6)) {
      case 0:
      case 1:
      case 2:
        return Mission();
      case 3:
        return RandomBytes(2000);
      case 4:
        return std::string(Pick(std::vector<std::size_t>{0, 1, 70000, 1100000}), Chance(0.5) ? ' ' : '[');
      default:
        return "{\"version\":1}";
    }
  }

  static std::string Chunked(const std::string& body, std::size_t piece) {
    std::string out;
    char hex[32];
    for (std::size_t i = 0; i < body.size(); i += piece) {
      const std::size_t n = std::min(piece, body.size() - i);
      std::snprintf(hex, sizeof hex, "%zx\r\n", n);
      out += hex + body.substr(i, n) + "\r\n";
    }
    return out + "0\r\n\r\n";
  }

  // A whole request, and whether to send it in small pieces.
  std::string Request(bool& trickle, bool& incomplete) {
    trickle = Chance(0.03);
    incomplete = false;
    if (Chance(0.04)) {
      incomplete = true;
      return RandomBytes(3000);
    }
    if (Chance(0.02)) return "\r\n\r\n";
    const std::string method = Method();
    std::string head = method + " " + Path() + " " + Version() + (Chance(0.03) ? "\n" : "\r\n");
    if (Chance(0.95)) head += "Host: 127.0.0.1\r\n";
    head += Auth();
    // Odd headers.
    switch (Below(14)) {
      case 0:
        head += "X-Big: " + std::string(Pick(std::vector<std::size_t>{8000, 9000, 70000}), 'b') + "\r\n";
        break;
      case 1:
        for (std::size_t i = 0, n = Pick(std::vector<std::size_t>{100, 1000, 5000}); i < n; ++i) {
          head += "X-H" + std::to_string(i) + ": v\r\n";
        }
        break;
      case 2:
        head += "NoColonHere\r\n";
        break;
      case 3:
        head += ": empty-name\r\n";
        break;
      case 4:
        head += "X-Ctl: a\x01\x7f\xff b\r\n";
        break;
      case 5:
        head +=
            "Range: bytes=" + Pick(std::vector<std::string>{"0-", "999999999-", "-1", "5-2", "a-b", "0-1,2-3,4-5"}) +
            "\r\n";
        break;
      case 6:
        head += "Expect: 100-continue\r\n";
        break;
      case 7:
        head += "Accept-Encoding: gzip, br, deflate\r\n";
        break;
      case 8:
        head += "Connection: keep-alive\r\n";
        break;
      case 9:
        head +=
            "Content-Type: " +
            Pick(std::vector<std::string>{"text/plain", "application/json; charset=utf-16",
                                          "multipart/form-data; boundary=x", "application/x-www-form-urlencoded", ""}) +
            "\r\n";
        break;
      default:
        break;
    }
    const bool wants_body = method == "POST" || method == "PUT" || method == "PATCH" || Chance(0.1);
    if (!wants_body) {
      if (Chance(0.05))
        head += "Content-Length: " + Pick(std::vector<std::string>{"-1", "abc", "10", "99999999999999999999"}) + "\r\n";
      return head + "\r\n";
    }
    const std::string body = Body();
    switch (Below(10)) {
      case 0:  // chunked, well formed
        return head + "Transfer-Encoding: chunked\r\n\r\n" + Chunked(body, 1 + Below(5000));
      case 1: {  // chunked, broken
        incomplete = true;
        static const std::vector<std::string> bad = {"zz\r\nabc\r\n0\r\n\r\n",
                                                     "ffffffffffffffff\r\nabc\r\n",
                                                     "5\r\nabc\r\n0\r\n\r\n",
                                                     "3\r\nabc",
                                                     "-1\r\n\r\n",
                                                     "0\r\nX-Trailer: " + std::string(9000, 't') + "\r\n\r\n"};
        return head + "Transfer-Encoding: chunked\r\n\r\n" + Pick(bad);
      }
      case 2:  // both
        return head + "Content-Length: " + std::to_string(body.size()) + "\r\nTransfer-Encoding: chunked\r\n\r\n" +
               body;
      case 3:  // Content-Length too small (the rest looks like a second request)
        return head + "Content-Length: " + std::to_string(body.size() / 2) + "\r\n\r\n" + body;
      case 4:  // Content-Length larger than the body: the server would wait for its read timeout
        incomplete = true;
        return head + "Content-Length: " + std::to_string(body.size() + 10) + "\r\n\r\n" + body;
      case 5:  // nonsense Content-Length
        return head + "Content-Length: " +
               Pick(std::vector<std::string>{"-5", "abc", "1e3", "18446744073709551617", " 12", "12, 12"}) +
               "\r\n\r\n" + body;
      case 6:  // duplicated
        return head + "Content-Length: " + std::to_string(body.size()) + "\r\nContent-Length: 0\r\n\r\n" + body;
      default:
        return head + "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" +
               body;
    }
  }

 private:
  std::mt19937_64 rng_;
  std::vector<std::string> missions_;
  std::string token_;
};

}  // namespace swarm_http_fuzz
