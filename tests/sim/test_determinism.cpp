// Same mission and seed give identical results (docs/STYLE.md 10): every logged double
// is bit-identical between two runs, and so are the result files.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "swarm/core/mission.hpp"
#include "swarm/sim/outputs.hpp"
#include "swarm/sim/simulation.hpp"

namespace swarm::sim {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

core::Mission GustyMission() {
  std::ifstream in(std::string(SWARM_SOURCE_DIR) + "/missions/paper_mission1.json");
  std::stringstream ss;
  ss << in.rdbuf();
  core::Mission m = core::ParseMissionText(ss.str());
  m.duration_s = 8.0;
  m.steady_from_s = 4.0;
  m.wind.gust_stddev_m_s = 0.3;  // seeded randomness in the loop
  m.wind.gust_seed = 11;
  m.uncertainty.mass_fraction = 0.1;
  m.uncertainty.inertia_fraction = 0.1;
  return m;
}

bool SameBits(const core::AgentSample& a, const core::AgentSample& b) {
  auto eq = [](const auto& x, const auto& y) {
    return std::memcmp(x.data(), y.data(), sizeof(double) * static_cast<std::size_t>(x.size())) == 0;
  };
  return a.t_s == b.t_s && eq(a.p_W, b.p_W) && eq(a.v_W, b.v_W) && eq(a.euler_rad, b.euler_rad) &&
         eq(a.rotor_rad_s, b.rotor_rad_s) && eq(a.u, b.u) && a.status == b.status;
}

TEST(Determinism, SameMissionAndSeedGiveIdenticalTelemetry) {
  const core::Mission m = GustyMission();
  SimOptions opt;
  opt.delivery.loss_probability = 0.2;  // seeded bus loss too
  opt.delivery.publish_period_s = 0.005;
  const SimResult a = Simulation(m, opt).Run();
  const SimResult b = Simulation(m, opt).Run();
  ASSERT_EQ(a.recording.records.size(), b.recording.records.size());
  for (std::size_t i = 0; i < a.recording.records.size(); ++i) {
    ASSERT_TRUE(SameBits(a.recording.records[i].s, b.recording.records[i].s)) << "record " << i;
  }
  EXPECT_GT(a.bus_samples_lost, 0u);
  EXPECT_EQ(a.bus_samples_lost, b.bus_samples_lost);

  // A different gust seed changes the flight (the seed is really used).
  core::Mission m2 = m;
  m2.wind.gust_seed = 12;
  const SimResult c = Simulation(m2, opt).Run();
  EXPECT_FALSE(SameBits(a.recording.records.back().s, c.recording.records.back().s));
}

TEST(Determinism, ResultFilesAreByteIdentical) {
  const core::Mission m = GustyMission();
  const fs::path dir = fs::temp_directory_path() / ("swarm_det_" + std::to_string(::getpid()));
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  for (const char* sub : {"a", "b"}) {
    const SimResult r = Simulation(m, {}).Run();
    WriteTelemetryCsv(r.recording, dir / sub / "telemetry.csv");
    WriteFlightLogFile(r.recording, dir / sub / "flight.swarmlog");
    WritePlots(r.recording, dir / sub);
  }
  int compared = 0;
  for (const auto& e : fs::directory_iterator(dir / "a")) {
    const std::string x = Slurp(e.path()), y = Slurp(dir / "b" / e.path().filename());
    EXPECT_FALSE(x.empty()) << e.path();
    EXPECT_TRUE(x == y) << e.path().filename();
    ++compared;
  }
  EXPECT_GE(compared, 8);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace swarm::sim
