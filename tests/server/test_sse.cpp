// SSE fan-out against a real swarm_server with five real agents (own DDS domain, TestDomain(4)) publishing at
// 100 Hz: 50 concurrent clients of the live stream for 60 s each receive every batch in order,
// with publish-to-client latency p99 <= 100 ms (the bound; docs/benchmarks.md
// "Mission server" has the benchmark). Also: Last-Event-ID resumes the live stream.
#include <gtest/gtest.h>

#include <cstdio>

#include "server_harness.hpp"

namespace swarm::servertest {
namespace {

class ServerSse : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Per process: ctest runs each test of the suite as its own process, maybe in parallel.
    dir_ = new std::string(TestDir("sse-" + std::to_string(getpid())));
    const int domain = TestDomain(4);
    server_ = new Server(*dir_, domain, {"--max-sse-clients", "100"});
    agents_ = new Agents(*dir_, domain);
    for (int id = 0; id < 5; ++id) agents_->Start(id);
    ASSERT_TRUE(WaitAgentsAlive(*server_, {0, 1, 2, 3, 4}, 30.0)) << "agents not alive; see " << *dir_;
  }
  static void TearDownTestSuite() {
    delete agents_;
    delete server_;
    delete dir_;
  }
  static std::string* dir_;
  static Server* server_;
  static Agents* agents_;
};
std::string* ServerSse::dir_ = nullptr;
Server* ServerSse::server_ = nullptr;
Agents* ServerSse::agents_ = nullptr;

TEST_F(ServerSse, FiftyClientsForSixtySecondsGetEveryBatchInOrderFast) {
  constexpr int kClients = 50;
  constexpr double kDuration_s = 60.0;
  std::string gauge;
  std::thread probe([&] {
    SleepS(10.0);
    auto c = server_->Client();
    const Reply m = Get(*c, "/metrics");
    const auto p = m.text.find("\nswarm_sse_clients ");
    if (p != std::string::npos) gauge = m.text.substr(p + 19, m.text.find('\n', p + 1) - p - 19);
  });
  const SseLoadResult r = RunSseLoad(*server_, "/api/v1/telemetry", kClients, kDuration_s);
  probe.join();
  const double p50 = Percentile(r.sample_latency_ms, 0.50), p99 = Percentile(r.sample_latency_ms, 0.99);
  const double f99 = Percentile(r.fanout_latency_ms, 0.99);
  std::printf(
      "%d clients x %.0f s: batches per client %llu..%llu (shortest span %.1f s, lowest rate %.2f Hz), gaps %llu, in "
      "order %d; publish-to-client latency "
      "p50 %.1f ms p99 %.1f ms max %.1f ms (%zu samples); batch-to-client p99 %.1f ms; sse_clients gauge %s\n",
      kClients, kDuration_s, static_cast<unsigned long long>(r.min_batches),
      static_cast<unsigned long long>(r.max_batches), r.min_span_s, r.min_rate_hz,
      static_cast<unsigned long long>(r.gaps), r.clients_in_order, p50, p99, Percentile(r.sample_latency_ms, 1.0),
      r.sample_latency_ms.size(), f99, gauge.c_str());
  EXPECT_EQ(r.http_errors, 0);
  EXPECT_EQ(r.clients_in_order, kClients);
  EXPECT_EQ(r.gaps, 0u);
  // Every client got the 25 Hz stream for the time it was connected (batch ids contiguous,
  // checked above) and stayed connected for most of the minute: 50 clients connecting on a
  // loaded 2-core machine may take a few seconds, so the count is not fixed (one client once
  // got 1392 of 1500 because it connected 4 s late, in order, without a gap).
  EXPECT_GE(r.min_rate_hz, 24.0);
  EXPECT_GE(r.min_span_s, kDuration_s - 10.0);
  EXPECT_LE(p99, 100.0);
  EXPECT_EQ(gauge, std::to_string(kClients));
}

TEST_F(ServerSse, LastEventIdResumesTheLiveStream) {
  std::uint64_t last = 0;
  int n = 0;
  ReadSse(
      *server_, "/api/v1/telemetry",
      [&](const SseEvent& e) {
        if (e.event != "telemetry") return true;
        last = std::stoull(e.id);
        return ++n < 20;
      },
      10.0);
  ASSERT_GT(last, 0u);
  SleepS(1.0);  // 25 batches go by
  std::uint64_t first = 0;
  ReadSse(*server_, "/api/v1/telemetry",
          [&](const SseEvent& e) {
            if (e.event != "telemetry") return true;
            first = std::stoull(e.id);
            return false;
          },
          10.0, {{"Last-Event-ID", std::to_string(last)}});
  EXPECT_EQ(first, last + 1);
}

}  // namespace
}  // namespace swarm::servertest
