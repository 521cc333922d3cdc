// swarm_agent --ids: the id list parser and the host's option checks.
#include <gtest/gtest.h>

#include <stdexcept>

#include "swarm/agent/agent_runner.hpp"
#include "swarm/agent/id_list.hpp"

namespace swarm::agent {
namespace {

std::string ErrorOf(const std::string& text, std::size_t max_ids = 1024) {
  try {
    ParseIdList(text, max_ids);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(IdList, ListsAndRangesComeOutAscendingAndUnique) {
  EXPECT_EQ(ParseIdList("7", 10), (std::vector<int>{7}));
  EXPECT_EQ(ParseIdList("0,5,10-13", 10), (std::vector<int>{0, 5, 10, 11, 12, 13}));
  EXPECT_EQ(ParseIdList("20-22,3", 10), (std::vector<int>{3, 20, 21, 22}));
  EXPECT_EQ(ParseIdList("65535", 10), (std::vector<int>{65535}));
  EXPECT_EQ(ParseIdList("4-4", 10), (std::vector<int>{4}));
  EXPECT_EQ(ParseIdList("0-1023", 1024).size(), 1024U);
}

TEST(IdList, BadListsNameTheirBadPart) {
  EXPECT_NE(ErrorOf("").find("empty item"), std::string::npos);
  EXPECT_NE(ErrorOf("1,,2").find("empty item"), std::string::npos);
  EXPECT_NE(ErrorOf("1,").find("empty item"), std::string::npos);
  EXPECT_NE(ErrorOf("a").find("'a' is not an id"), std::string::npos);
  EXPECT_NE(ErrorOf("1-x").find("'1-x' is not an id"), std::string::npos);
  EXPECT_NE(ErrorOf("3 ").find("'3 ' is not an id"), std::string::npos);
  EXPECT_NE(ErrorOf("65536").find("id 65536 in '65536' is outside [0, 65535]"), std::string::npos);
  EXPECT_NE(ErrorOf("99999999999").find("outside"), std::string::npos);
  EXPECT_NE(ErrorOf("5-2").find("range '5-2' ends below its start"), std::string::npos);
  EXPECT_NE(ErrorOf("1,3,1-2").find("id 1 is listed twice"), std::string::npos);
  EXPECT_NE(ErrorOf("0-10", 10).find("names more than 10 ids"), std::string::npos);
  // A huge range is refused before it is expanded.
  EXPECT_NE(ErrorOf("0-65535", 1024).find("names more than 1024 ids"), std::string::npos);
}

TEST(IdList, TextReadsBackAsTheSameIds) {
  for (const std::vector<int>& ids : std::vector<std::vector<int>>{
           {0}, {0, 1}, {0, 1, 2}, {0, 5, 10, 11, 12, 13}, {1, 3, 5}, {7, 8, 20, 21, 22, 65535}}) {
    const std::string text = IdListText(ids);
    EXPECT_EQ(ParseIdList(text, 100), ids) << text;
  }
  EXPECT_EQ(IdListText({0, 1, 2, 3, 9}), "0-3,9");
  EXPECT_EQ(IdListText({4, 5}), "4,5");
}

TEST(AgentHostOptions, PathsTakeTheAgentIdAndAHostNeedsThem) {
  EXPECT_EQ(PathForAgent("/tmp/agent{id}.csv", 12), "/tmp/agent12.csv");
  EXPECT_EQ(PathForAgent("{id}/{id}.json", 3), "3/3.json");
  EXPECT_EQ(PathForAgent("plain.csv", 3), "plain.csv");
  AgentOptions o;
  o.agent_ids = {1, 2, 3};
  EXPECT_EQ(HostedIds(o), (std::vector<int>{1, 2, 3}));
  EXPECT_NO_THROW(Validate(o));
  o.record_path = "/tmp/all.csv";
  EXPECT_THROW(
      {
        try {
          Validate(o);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("--record must contain {id}"), std::string::npos) << e.what();
          throw;
        }
      },
      std::invalid_argument);
  o.record_path = "/tmp/agent{id}.csv";
  o.stats_path = "/tmp/stats.json";
  EXPECT_THROW(Validate(o), std::invalid_argument);
  o.stats_path.clear();
  o.agent_ids = {3, 2};
  EXPECT_THROW(Validate(o), std::invalid_argument);
  o.agent_ids.clear();
  o.agent_id = 9;
  o.record_path = "/tmp/one.csv";  // one agent: any path
  EXPECT_EQ(HostedIds(o), (std::vector<int>{9}));
  EXPECT_NO_THROW(Validate(o));
}

TEST(AgentHostOptions, Ros2OptionsAreCheckedAndNamed) {
  auto error_of = [](const AgentOptions& o) -> std::string {
    try {
      Validate(o);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  AgentOptions o;
  o.ros2 = true;
  EXPECT_EQ(error_of(o), "");
  o.ros2_rate_hz = 150.0;  // above --rate-hz 100
  EXPECT_EQ(error_of(o), "--ros2-rate-hz must be in (0, --rate-hz]");
  o.ros2_rate_hz = 100.0;
  EXPECT_EQ(error_of(o), "");
  o.mode = dds::Mode::kLockstep;
  EXPECT_EQ(error_of(o), "--ros2 publishes in real time only: not with --mode lockstep");
}

}  // namespace
}  // namespace swarm::agent
