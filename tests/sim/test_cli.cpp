// swarm_sim as a user runs it: real process, real files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string out;
};

Result RunSim(const std::string& args) {
  const std::string cmd = std::string(SWARM_BINARY_DIR) + "/sim/swarm_sim " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  const int status = ::pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class SimCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("swarm_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  const std::string missions_ = std::string(SWARM_SOURCE_DIR) + "/missions/";
};

TEST_F(SimCli, RunWritesEveryResultAndPrintsWhere) {
  const Result r = RunSim("run " + missions_ + "paper_mission1.json --out " + (dir_ / "m1").string());
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"metrics.json", "telemetry.csv", "mission.json", "config.json", "flight.swarmlog",
                        "flight.mcap", "plots/trajectories_3d.svg", "plots/formation_error.svg", "plots/position.svg",
                        "plots/attitude.svg", "plots/controls.svg", "plots/surfaces.svg"}) {
    EXPECT_TRUE(fs::exists(dir_ / "m1" / f)) << f;
  }
  EXPECT_NE(r.out.find("results: "), std::string::npos);
  const auto metrics = nlohmann::json::parse(Slurp(dir_ / "m1" / "metrics.json"));
  EXPECT_EQ(metrics["integrator"], "rk4");
  EXPECT_EQ(metrics["agents"].size(), 3u);
  EXPECT_EQ(metrics["agents"][1]["role"], "follower");
  EXPECT_LE(metrics["agents"][1]["formation_rms_m"].get<double>(), 0.010);
  EXPECT_GT(metrics["agent_steps_per_s"].get<double>(), 0.0);
}

TEST_F(SimCli, TwoRunsAreByteIdenticalApartFromWallClockFields) {
  // The logs' start time is the wall clock unless given: the same for both runs here.
  for (const char* sub : {"a", "b"}) {
    const Result r = RunSim("run " + missions_ + "paper_mission2.json -q --start-unix-ns 1700000000000000000 --out " +
                            (dir_ / sub).string());
    ASSERT_EQ(r.code, 0) << r.out;
  }
  for (const char* f : {"telemetry.csv", "flight.swarmlog", "flight.mcap", "mission.json", "config.json",
                        "plots/trajectories_3d.svg", "plots/controls.svg"}) {
    EXPECT_TRUE(Slurp(dir_ / "a" / f) == Slurp(dir_ / "b" / f)) << f;
  }
  auto strip = [](nlohmann::json j) {
    j.erase("wall_time_s");
    j.erase("agent_steps_per_s");
    return j.dump();
  };
  EXPECT_EQ(strip(nlohmann::json::parse(Slurp(dir_ / "a" / "metrics.json"))),
            strip(nlohmann::json::parse(Slurp(dir_ / "b" / "metrics.json"))));
}

TEST_F(SimCli, InvalidMissionNamesThePathAndWritesNothing) {
  std::ofstream(dir_ / "bad.json") << R"({"version":1,"duration_s":30,"trajectory":{"type":"spiral"},
    "formation":{"slots":[{"id":1,"distance_m":2,"angle_rad":1.0},{"id":1,"distance_m":4,"angle_rad":1.0}]}})";
  const Result r = RunSim("run " + (dir_ / "bad.json").string() + " --out " + (dir_ / "out").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("/formation/slots/1/id"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "out"));
}

TEST_F(SimCli, BadFlagsAreRejectedClearly) {
  Result r = RunSim("run " + missions_ + "paper_mission1.json --out " + (dir_ / "o").string() + " --loss 1.5");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("loss"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
  r = RunSim("run " + missions_ + "paper_mission1.json --out " + (dir_ / "o").string() + " --kill 7@3");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("agent 7"), std::string::npos) << r.out;
  r = RunSim("run " + missions_ + "paper_mission1.json --out " + (dir_ / "o").string() + " --restart 2@5");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("restart of agent 2 at 5 s: it must be killed before"), std::string::npos) << r.out;
  r = RunSim("run " + missions_ + "paper_mission1.json --out " + (dir_ / "o").string() + " --controller pid");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("pid"), std::string::npos) << r.out;
  r = RunSim("fly");
  EXPECT_NE(r.code, 0);
}

TEST_F(SimCli, FormationFrameOverrideReachesTheEffectiveMission) {
  const std::string run = "run " + missions_ + "paper_mission1.json --no-plots --quiet --out ";
  Result r = RunSim(run + (dir_ / "w").string() + " --formation-frame world");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir_ / "w" / "mission.json")).at("formation").at("frame"), "world");
  r = RunSim(run + (dir_ / "o").string() + " --formation-frame body");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("leader, reference, world"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(SimCli, CompareWritesItsTable) {
  const Result r = RunSim("compare --out " + dir_.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("| ntstsmc | sat |"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_ / "compare.md"));
  const auto rows = nlohmann::json::parse(Slurp(dir_ / "compare.json"));
  EXPECT_EQ(rows.size(), 12u);
}

TEST_F(SimCli, ValidateAcceptsTheShippedMissions) {
  for (const auto& e : fs::directory_iterator(missions_)) {
    if (e.path().extension() != ".json") continue;
    const Result r = RunSim("validate " + e.path().string());
    EXPECT_EQ(r.code, 0) << e.path() << "\n" << r.out;
  }
}

// A crossing swap: refused without avoidance (the message names the rule and the path, as the
// REST body does), accepted with it and a warning naming the pair.
TEST_F(SimCli, ValidateWarnsOfAConflictTheFilterResolves) {
  nlohmann::json d = nlohmann::json::parse(Slurp(fs::path(missions_) / "paper_mission1.json"));
  d["events"] = nlohmann::json::array({{{"at_s", 10},
                                        {"formation",
                                         {{"slots",
                                           {{{"id", 1}, {"distance_m", 2}, {"angle_rad", 2.0943951023931953}},
                                            {{"id", 2}, {"distance_m", 2}, {"angle_rad", 1.0471975511965976}}}}}},
                                        {"transition_s", 4},
                                        {"assign", "ids"}}});
  const fs::path off = dir_ / "swap_off.json", on = dir_ / "swap_on.json";
  std::ofstream(off) << d.dump();
  d["safety"] = {{"avoidance", {{"enabled", true}}}};
  std::ofstream(on) << d.dump();
  const Result refused = RunSim("validate " + off.string());
  EXPECT_EQ(refused.code, 2) << refused.out;
  EXPECT_NE(refused.out.find("[transition_conflict at /events/0]"), std::string::npos) << refused.out;
  const Result warned = RunSim("validate " + on.string());
  EXPECT_EQ(warned.code, 0) << warned.out;
  EXPECT_NE(warned.out.find("warning: agents 1 and 2 would come within"), std::string::npos) << warned.out;
  EXPECT_NE(warned.out.find("[transition_conflict at /events/0]"), std::string::npos) << warned.out;
}

}  // namespace
