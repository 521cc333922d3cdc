// swarm_formation_error: a follower's true formation error from the agents' own CSV records
// (swarm_agent --record), against its leader's recorded state interpolated to each follower
// sample (tests/agent/agent_harness.hpp FormationErrors). For the shell fault tests.
//   swarm_formation_error MISSION.json LEADER.csv FOLLOWER.csv FOLLOWER_ID [FROM_S TO_S]
// Prints one JSON object: samples, rms_m, max_m, p99_m, settled_t_s (first mission time from
// which every later sample is within 5 cm), leader_gap_max_s (longest gap in the leader's
// record, which FormationErrors skips). Uses only the rows of the leader's last mission id.
#include <cstdio>
#include <limits>

#include "../agent/agent_harness.hpp"

int main(int argc, char** argv) {
  namespace core = swarm::core;
  namespace agent = swarm::agent;
  namespace test = swarm::test;
  if (argc != 5 && argc != 7) {
    std::fprintf(stderr,
                 "usage: swarm_formation_error MISSION.json LEADER.csv FOLLOWER.csv FOLLOWER_ID [FROM_S TO_S]\n");
    return 2;
  }
  try {
    const core::Mission m = core::ParseMissionText(test::ReadText(argv[1]));
    const auto L_all = agent::ReadRecord(argv[2]);
    const auto F_all = agent::ReadRecord(argv[3]);
    const int id = std::atoi(argv[4]);
    const double from = argc == 7 ? std::atof(argv[5]) : -1e9;
    const double to = argc == 7 ? std::atof(argv[6]) : 1e9;
    if (L_all.empty()) throw std::runtime_error("empty leader record");
    const std::uint64_t mid = L_all.back().mission_id;
    std::vector<agent::RecordRow> L, F;
    for (const auto& r : L_all) {
      if (r.mission_id == mid) L.push_back(r);
    }
    for (const auto& r : F_all) {
      if (r.mission_id == mid) F.push_back(r);
    }
    const core::SlotSpec* s = m.SlotOf(id);
    if (s == nullptr) throw std::runtime_error("agent " + std::to_string(id) + " has no slot in the mission");
    const auto all = test::FormationErrors(F, L, s->offset_m, s->dz_m);
    const auto e = test::FormationErrors(F, L, s->offset_m, s->dz_m, from, to);
    std::vector<double> v;
    for (const auto& x : e) v.push_back(x.error_m);
    std::sort(v.begin(), v.end());
    const double p99 = v.empty()
                           ? std::numeric_limits<double>::quiet_NaN()
                           : v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
    double settled = NAN;
    for (auto it = all.rbegin(); it != all.rend() && it->error_m <= 0.05; ++it) settled = it->t_s;
    double gap = 0.0;
    for (std::size_t i = 1; i < L.size(); ++i) gap = std::max(gap, L[i].s.t_s - L[i - 1].s.t_s);
    auto num = [](double x) {
      char b[32];
      std::snprintf(b, sizeof b, "%.6f", x);
      return std::isfinite(x) ? std::string(b) : std::string("null");
    };
    std::printf(
        "{\"samples\": %zu, \"rms_m\": %s, \"max_m\": %s, \"p99_m\": %s, \"settled_t_s\": %s, "
        "\"leader_gap_max_s\": %s}\n",
        e.size(), num(test::Rms(e)).c_str(),
        num(e.empty() ? std::numeric_limits<double>::quiet_NaN() : test::MaxOf(e)).c_str(), num(p99).c_str(),
        num(settled).c_str(), num(gap).c_str());
    return e.empty() ? 1 : 0;
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "swarm_formation_error: %s\n", ex.what());
    return 1;
  }
}
