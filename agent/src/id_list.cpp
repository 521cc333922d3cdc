// Agent id lists (swarm/agent/id_list.hpp).
#include "swarm/agent/id_list.hpp"

#include <algorithm>
#include <charconv>
#include <stdexcept>

namespace swarm::agent {

namespace {

constexpr int kMaxId = 65535;

int ReadId(const std::string& item, const std::string& part) {
  int v = -1;
  const char* end = part.data() + part.size();
  const auto [p, ec] = std::from_chars(part.data(), end, v);
  if (part.empty() || ec == std::errc::invalid_argument || p != end) {
    throw std::invalid_argument("'" + item + "' is not an id or a range of ids (e.g. 7 or 10-19)");
  }
  if (ec == std::errc::result_out_of_range || v < 0 || v > kMaxId) {
    throw std::invalid_argument("id " + part + " in '" + item + "' is outside [0, " + std::to_string(kMaxId) + "]");
  }
  return v;
}

}  // namespace

std::vector<int> ParseIdList(const std::string& text, std::size_t max_ids) {
  std::vector<int> ids;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (item.empty()) throw std::invalid_argument("empty item in the id list '" + text + "'");
    const std::size_t dash = item.find('-');
    const int lo = ReadId(item, item.substr(0, dash));
    const int hi = dash == std::string::npos ? lo : ReadId(item, item.substr(dash + 1));
    if (hi < lo) throw std::invalid_argument("range '" + item + "' ends below its start");
    if (ids.size() + static_cast<std::size_t>(hi - lo) + 1 > max_ids) {
      throw std::invalid_argument("the id list '" + text + "' names more than " + std::to_string(max_ids) + " ids");
    }
    for (int v = lo; v <= hi; ++v) ids.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  if (dup != ids.end()) throw std::invalid_argument("id " + std::to_string(*dup) + " is listed twice");
  return ids;
}

std::string IdListText(const std::vector<int>& ids) {
  std::string out;
  for (std::size_t i = 0; i < ids.size();) {
    std::size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
    if (!out.empty()) out += ",";
    out += std::to_string(ids[i]);
    if (j > i) out += (j == i + 1 ? "," : "-") + std::to_string(ids[j]);
    i = j + 1;
  }
  return out;
}

}  // namespace swarm::agent
