// Core speed: the full agent step (RK4 plant + NTST + formation law), with the safety filter
// and 0, 4 or 12 neighbours, the in-process swarm
// at 1, 10, 100 and 1000 agents, and mission parsing against the array length. Run: build/bench/bench_core
// --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true (docs/benchmarks.md).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "../tests/core/mission_text.hpp"
#include "swarm/core/agent_core.hpp"
#include "swarm/core/mission.hpp"
#include "swarm/sim/simulation.hpp"

namespace {

using namespace swarm;

core::Mission LineMission(int followers, double duration_s) {
  core::Mission m;
  m.name = "bench";
  m.duration_s = duration_s;
  m.steady_from_s = duration_s / 2;
  m.trajectory.type = core::TrajectoryType::kSPath;
  for (int i = 1; i <= followers; ++i) {
    core::SlotSpec s;
    s.id = i;
    const double d = 2.0 * i;
    s.offset_m = core::Vec2(d * std::cos(core::kPi / 3), d * std::sin(core::kPi / 3));
    m.slots.push_back(s);
  }
  return m;
}

void BM_LeaderStep(benchmark::State& state) {
  const core::Mission m = LineMission(1, 1e9);
  core::AgentCore a(0, core::Vec3::Zero());
  a.SetMission(m);
  for (auto _ : state) benchmark::DoNotOptimize(a.Step(nullptr));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LeaderStep);

void BM_FollowerStep(benchmark::State& state) {
  // The full follower step: leader sample validation + extrapolation, formation law (ismc),
  // NTST position and attitude loops, mixer, RK4 plant with drag.
  const core::Mission m = LineMission(1, 1e9);
  core::AgentCore leader(0, core::Vec3::Zero()), follower(1, core::Vec3::Zero());
  leader.SetMission(m);
  follower.SetMission(m);
  core::AgentSample ls = leader.Step(nullptr);
  for (auto _ : state) {
    benchmark::DoNotOptimize(follower.Step(&ls));
    ls = leader.Step(nullptr);  // keeps the leader moving; counted separately below
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("includes one leader step per iteration");
}
BENCHMARK(BM_FollowerStep);

/// The follower step with the safety filter on (MATH.md §11) and N neighbours within radius_m,
/// r0 to r0 + 0.7 m around the follower's slot: neighbour selection, one reciprocal row each,
/// the QP. `closing_m_s` 0: they hover 1.5-2.2 m away (rows built, none active: a formation
/// holding 1.5 m slots); 0.5: they close on it from all sides 0.9-1.6 m away, for ever (every
/// row active, the solver at its iteration bound: the worst case). active_share: the share of
/// steps with an active row.
void AvoidingFollowerStep(benchmark::State& state, double r0, double closing_m_s) {
  const int n = static_cast<int>(state.range(0));
  core::Mission m = LineMission(1, 1e9);
  m.trajectory.type = core::TrajectoryType::kHover;
  m.safety.avoidance.enabled = true;
  core::AgentCore leader(0, core::Vec3::Zero()), follower(1, core::Vec3::Zero());
  leader.SetMission(m);
  follower.SetMission(m);
  core::AgentSample ls = leader.Step(nullptr);
  const core::Vec3 slot(m.slots[0].offset_m.x(), m.slots[0].offset_m.y(), 0.0);
  std::vector<core::AgentSample> nbr(static_cast<std::size_t>(n));
  std::vector<const core::AgentSample*> ptrs;
  for (int j = 0; j < n; ++j) {
    core::AgentSample& s = nbr[static_cast<std::size_t>(j)];
    const double a = 2.0 * core::kPi * j / std::max(1, n), r = r0 + 0.7 * (j % 3) / 2.0;
    const core::Vec3 dir = core::Vec3(std::cos(a), std::sin(a), 0.2 * ((j % 2) ? 1.0 : -1.0)).normalized();
    s.agent_id = static_cast<std::uint16_t>(10 + j);
    s.status = core::AgentStatus::kFlying;
    s.role = core::AgentRole::kFollower;
    s.avoiding = true;
    s.p_W = slot + r * dir;
    s.v_W = -closing_m_s * dir;
    ptrs.push_back(&s);
  }
  for (auto _ : state) {
    for (core::AgentSample& s : nbr) s.t_s = follower.time_s();  // fresh: no extrapolation age
    benchmark::DoNotOptimize(follower.Step(&ls, ptrs));
    ls = leader.Step(nullptr);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["active_share"] = static_cast<double>(follower.safety_stats().active_steps) /
                                   std::max<double>(1.0, static_cast<double>(state.iterations()));
  state.SetLabel("includes one leader step per iteration");
}
void BM_AvoidingFollowerStep(benchmark::State& state) { AvoidingFollowerStep(state, 1.5, 0.0); }
BENCHMARK(BM_AvoidingFollowerStep)->Arg(0)->Arg(4)->Arg(12);
void BM_AvoidingFollowerStepAllRowsActive(benchmark::State& state) { AvoidingFollowerStep(state, 0.9, 0.5); }
BENCHMARK(BM_AvoidingFollowerStepAllRowsActive)->Arg(4)->Arg(12);

void BM_SwarmSim(benchmark::State& state) {
  // Agent steps per second of the whole in-process swarm (bus, truth metrics, no recording).
  const int agents = static_cast<int>(state.range(0));
  const double duration = std::max(0.05, 20.0 / agents);  // ~20k agent steps per run
  const core::Mission m = LineMission(agents - 1, duration);
  sim::SimOptions opt;
  opt.record = false;
  double steps = 0;
  for (auto _ : state) {
    sim::Simulation s(m, opt);
    auto r = s.Run();
    benchmark::DoNotOptimize(r);
    steps += agents * (duration / 1e-3 + 1);
  }
  state.counters["agent_steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
  state.counters["ns_per_agent_step"] =
      benchmark::Counter(steps / 1e9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SwarmSim)->Arg(1)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMillisecond);

// A valid mission with n waypoints: parsed and validated in full.
std::string WaypointsText(std::int64_t n) {
  std::string text = R"({"version":1,"duration_s":3600,"trajectory":{"type":"waypoints","waypoints":[)";
  for (std::int64_t i = 0; i < n; ++i) {
    text += (i > 0 ? "," : "") + std::string(R"({"t_s":)") + std::to_string(0.1 * static_cast<double>(i)) +
            R"(,"p_m":[)" + std::to_string(i % 100) + "," + std::to_string(i / 100) + ",1]}";
  }
  return text + "]}}";
}

void BM_ParseMissionSlots(benchmark::State& state) {
  const std::string text = swarm::core::fixtures::SlotsText(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    try {
      benchmark::DoNotOptimize(core::ParseMissionText(text));
    } catch (const core::MissionError& e) {
      benchmark::DoNotOptimize(e.rule().size());
    }
  }
  state.SetComplexityN(state.range(0));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}
// 100000 slots (2.9 MB) stop at the 10001st element; not part of the complexity fit.
BENCHMARK(BM_ParseMissionSlots)
    ->Arg(1000)
    ->Arg(3000)
    ->Arg(10000)
    ->Complexity(benchmark::oN)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseMissionSlots)->Arg(100000)->Unit(benchmark::kMillisecond);

void BM_ParseMissionWaypoints(benchmark::State& state) {
  const std::string text = WaypointsText(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(core::ParseMissionText(text));
  state.SetComplexityN(state.range(0));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(text.size()));
}
BENCHMARK(BM_ParseMissionWaypoints)
    ->Arg(100)
    ->Arg(1000)
    ->Arg(10000)
    ->Complexity(benchmark::oN)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
