// core::SeparationMonitor (the spatial-hash closest-approach monitor) against
// core::SeparationMetrics (every pair) on random swarms, its episodes against a brute-force
// replay of the same rule, and its cost at 200 agents.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <map>
#include <tuple>
#include <utility>
#include <vector>

#include "swarm/core/rng.hpp"
#include "swarm/core/separation.hpp"
#include "swarm/core/separation_monitor.hpp"

namespace swarm::core {
namespace {

/// The episode rule of separation_monitor.hpp replayed over every pair.
class BruteEpisodes {
 public:
  BruteEpisodes(std::vector<int> ids, double limit) : ids_(std::move(ids)), limit_(limit) {}
  void Add(double t, const std::vector<Vec3>& p, const std::vector<bool>& alive, std::vector<SeparationEpisode>& out) {
    std::vector<std::pair<std::size_t, std::size_t>> starts;
    for (auto it = open_.begin(); it != open_.end();) {
      const auto [i, k] = it->first;
      const bool present = alive[i] && alive[k];
      const double d = present ? (p[i] - p[k]).norm() : it->second;
      if (present && d < limit_ * (1.0 + SeparationMonitor::kClearMargin)) {
        it->second = d;
        ++it;
        continue;
      }
      out.push_back({std::min(ids_[i], ids_[k]), std::max(ids_[i], ids_[k]), d, t, true});
      it = open_.erase(it);
    }
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::size_t k = i + 1; k < p.size(); ++k) {
        if (!alive[i] || !alive[k]) continue;
        const double d = (p[i] - p[k]).norm();
        if (d < limit_ && open_.emplace(std::make_pair(i, k), d).second) {
          out.push_back({std::min(ids_[i], ids_[k]), std::max(ids_[i], ids_[k]), d, t, false});
        }
      }
    }
  }

 private:
  std::vector<int> ids_;
  double limit_;
  std::map<std::pair<std::size_t, std::size_t>, double> open_;
};

void ExpectSameEpisodes(std::vector<SeparationEpisode> a, std::vector<SeparationEpisode> b, const char* where) {
  const auto key = [](const SeparationEpisode& e) { return std::make_tuple(e.cleared, e.id_a, e.id_b); };
  std::sort(a.begin(), a.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
  std::sort(b.begin(), b.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
  ASSERT_EQ(a.size(), b.size()) << where;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(key(a[i]), key(b[i])) << where;
    EXPECT_EQ(a[i].distance_m, b[i].distance_m) << where;
    EXPECT_EQ(a[i].t_s, b[i].t_s) << where;
  }
}

// Random swarms: n agents (ids shuffled, not sorted) on a random walk in a box scaled so that
// pairs come below the threshold now and then; agents drop out and come back.
TEST(SeparationMonitor, EqualsEveryPairOnRandomSwarms) {
  Rng rng(16);
  std::uint64_t episodes_seen = 0;
  for (int c = 0; c < 40; ++c) {
    const auto n = static_cast<std::size_t>(2 + rng.NextU64() % 60);
    const double limit = rng.Uniform(0.2, 1.0);
    const double box = limit * rng.Uniform(1.0, 6.0) * std::cbrt(static_cast<double>(n));
    const bool flat = c % 3 == 0;  // a formation at one height
    std::vector<int> ids(n);
    for (std::size_t i = 0; i < n; ++i) ids[i] = static_cast<int>((i * 7 + 3) % 101);
    std::vector<Vec3> p(n);
    for (auto& q : p) q = Vec3(rng.Uniform(0, box), rng.Uniform(0, box), flat ? 1.0 : rng.Uniform(0, box));
    std::vector<bool> alive(n, true);
    SeparationMetrics every(ids, limit, 0.01);
    SeparationMonitor fast(ids, limit, 0.01);
    BruteEpisodes brute(ids, limit);
    for (int k = 0; k < 150; ++k) {
      const double t = 0.01 * k;
      for (std::size_t i = 0; i < n; ++i) {
        p[i] += Vec3(rng.Normal(), rng.Normal(), flat ? 0.0 : rng.Normal()) * (0.05 * limit);
        if (rng.Uniform() < 0.01) alive[i] = !alive[i];
      }
      every.Add(t, p, alive);
      std::vector<SeparationEpisode> got, want;
      fast.Add(t, p, alive, &got);
      brute.Add(t, p, alive, want);
      ExpectSameEpisodes(got, want, "episodes");
    }
    const SeparationSummary& a = fast.Result();
    const SeparationSummary& b = every.Result();
    SCOPED_TRACE("case " + std::to_string(c) + ", n " + std::to_string(n));
    EXPECT_EQ(a.min_m, b.min_m);
    EXPECT_EQ(a.id_a, b.id_a);
    EXPECT_EQ(a.id_b, b.id_b);
    EXPECT_EQ(a.t_s, b.t_s);
    EXPECT_EQ(a.time_below_min_s, b.time_below_min_s);
    EXPECT_EQ(a.threshold_m, b.threshold_m);
    ASSERT_EQ(a.agent_min_m.size(), b.agent_min_m.size());
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(a.agent_min_m[i], b.agent_min_m[i]) << "agent " << ids[i];
    episodes_seen += fast.episodes();
  }
  EXPECT_GT(episodes_seen, 100u);  // the cases do bring pairs below the threshold
}

// A lattice: many pairs at exactly the same distance; the pair reported is the one the double
// loop meets first.
TEST(SeparationMonitor, TiesGoToTheFirstPairInTheOrderOfTheIds) {
  std::vector<int> ids;
  std::vector<Vec3> p;
  for (int i = 0; i < 25; ++i) {
    ids.push_back(40 - i);
    p.emplace_back(0.8 * (i % 5), 0.8 * (i / 5), 1.0);
  }
  const std::vector<bool> alive(ids.size(), true);
  SeparationMetrics every(ids, 0.5, 0.01);
  SeparationMonitor fast(ids, 0.5, 0.01);
  for (int k = 0; k < 3; ++k) {
    every.Add(0.01 * k, p, alive);
    fast.Add(0.01 * k, p, alive);
  }
  EXPECT_EQ(fast.Result().min_m, every.Result().min_m);
  EXPECT_EQ(fast.Result().id_a, every.Result().id_a);
  EXPECT_EQ(fast.Result().id_b, every.Result().id_b);
  EXPECT_EQ(fast.Result().t_s, 0.0);
  EXPECT_EQ(fast.Result().time_below_min_s, 0.0);
}

// Two agents come within the minimum, hover around it (one episode, not one per dip), leave,
// come back, and one drops out while too close.
TEST(SeparationMonitor, OneEpisodePerApproachClearedAboveTheMarginOrOnADropOut) {
  const std::vector<int> ids = {0, 1, 2};
  SeparationMonitor mon(ids, 0.5, 0.01);
  std::vector<bool> alive = {true, true, true};
  std::vector<SeparationEpisode> ev;
  const auto at = [&](double t, double gap) {
    const std::vector<Vec3> p = {Vec3(0, 0, 1), Vec3(gap, 0, 1), Vec3(10, 0, 1)};
    mon.Add(t, p, alive, &ev);
  };
  at(0.00, 2.0);
  at(0.01, 0.45);  // in
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].id_a, 0);
  EXPECT_EQ(ev[0].id_b, 1);
  EXPECT_DOUBLE_EQ(ev[0].distance_m, 0.45);
  EXPECT_FALSE(ev[0].cleared);
  at(0.02, 0.505);  // above the minimum, inside the margin: still the same episode
  at(0.03, 0.49);
  EXPECT_EQ(ev.size(), 1u);
  ASSERT_EQ(mon.Active().size(), 1u);
  EXPECT_DOUBLE_EQ(mon.Active()[0].distance_m, 0.49);
  EXPECT_DOUBLE_EQ(mon.Active()[0].t_s, 0.01);
  at(0.04, 0.6);  // out
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_TRUE(ev[1].cleared);
  EXPECT_DOUBLE_EQ(ev[1].distance_m, 0.6);
  EXPECT_DOUBLE_EQ(ev[1].t_s, 0.04);
  EXPECT_TRUE(mon.Active().empty());
  at(0.05, 0.3);  // a second episode
  alive[1] = false;
  at(0.06, 0.3);  // agent 1 dropped out: cleared with the last distance
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_FALSE(ev[2].cleared);
  EXPECT_TRUE(ev[3].cleared);
  EXPECT_DOUBLE_EQ(ev[3].distance_m, 0.3);
  EXPECT_EQ(mon.episodes(), 2u);
  const SeparationSummary& r = mon.Result();
  EXPECT_DOUBLE_EQ(r.min_m, 0.3);
  EXPECT_DOUBLE_EQ(r.t_s, 0.05);
  EXPECT_NEAR(r.time_below_min_s, 0.03, 1e-12);  // 0.01, 0.03, 0.05 (0.505 is above)
  EXPECT_DOUBLE_EQ(r.agent_min_m[2], 8.0);       // agent 1 at x = 2 at t = 0
  std::vector<SeparationEpisode> none;
  mon.Add(0.07, std::vector<Vec3>{Vec3(0, 0, 1), Vec3(0.1, 0, 1), Vec3(10, 0, 1)}, alive, &none, 5);
  EXPECT_TRUE(none.empty());
  EXPECT_NEAR(mon.Result().time_below_min_s, 0.03, 1e-12);  // agent 1 is out: nothing below
}

// 200 agents in a 14 x 15 grid 2 m apart, jittering about their points: after the first
// sample (everyone's minimum unknown: every pair) each agent looks at its neighbouring cells
// only, with the same results as every pair. Prints the time per sample of both.
TEST(SeparationMonitor, LooksAtNeighboursOnlyAt200Agents) {
  constexpr std::size_t n = 200;
  std::vector<int> ids(n);
  std::vector<Vec3> base(n), p(n);
  for (std::size_t i = 0; i < n; ++i) {
    ids[i] = static_cast<int>(i);
    base[i] = Vec3(2.0 * static_cast<double>(i % 14), 2.0 * static_cast<double>(i / 14), 5.0);
  }
  const std::vector<bool> alive(n, true);
  SeparationMonitor mon(ids, 0.5, 0.01);
  SeparationMetrics every(ids, 0.5, 0.01);
  Rng rng(3);
  constexpr int kSamples = 1000;
  std::vector<std::vector<Vec3>> samples(kSamples, base);
  for (auto& s : samples) {
    for (auto& q : s) q += Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 0.02;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t worst = 0;
  for (int k = 0; k < kSamples; ++k) {
    mon.Add(0.01 * k, samples[static_cast<std::size_t>(k)], alive);
    if (k == 0) {
      EXPECT_EQ(mon.pairs_tested(), n * (n - 1));
    } else {
      worst = std::max(worst, mon.pairs_tested());
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  for (int k = 0; k < kSamples; ++k) every.Add(0.01 * k, samples[static_cast<std::size_t>(k)], alive);
  const auto t2 = std::chrono::steady_clock::now();
  const auto us = [](auto d) { return std::chrono::duration<double, std::micro>(d).count() / kSamples; };
  std::printf("200 agents: %.1f us per sample (SeparationMonitor), %.1f us (every pair); %zu pairs at most\n",
              us(t1 - t0), us(t2 - t1), worst);
  EXPECT_LT(worst, 16 * n) << "pairs per sample (every pair: " << n * (n - 1) / 2 << ")";
  EXPECT_EQ(mon.Result().min_m, every.Result().min_m);
  EXPECT_EQ(mon.Result().id_a, every.Result().id_a);
  EXPECT_EQ(mon.Result().id_b, every.Result().id_b);
  EXPECT_EQ(mon.Result().agent_min_m, every.Result().agent_min_m);
  EXPECT_GT(mon.Result().min_m, 1.7);
}

}  // namespace
}  // namespace swarm::core
