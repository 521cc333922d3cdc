// ParseMissionText: mission JSON text to a Mission, with the checks only the text can show.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mission_format.hpp"
#include "mission_json_reader.hpp"
#include "swarm/core/mission.hpp"

namespace swarm::core {

using namespace mission_detail;

namespace {

// Builds the document from nlohmann's SAX events and checks, in the same single pass, what a
// parsed document can no longer show (repeated keys, number overflow, nesting depth). Linear
// in the text: nlohmann's callback parser (json::parse with a parser_callback_t) scans the
// parent container on every object_end, which made an array of n objects cost O(n^2)
// (40000 slots took 1.4 s, 10^6 would take minutes; a mission from the wire must not stall an
// agent). JSON pointers are built only for an error.
class TextParser {
 public:
  json Take() { return std::move(root_); }

  bool null() { return Put(json(nullptr)); }
  bool boolean(bool b) { return Put(json(b)); }
  bool number_integer(json::number_integer_t v) { return Put(json(v)); }
  bool number_unsigned(json::number_unsigned_t v) { return Put(json(v)); }
  bool number_float(json::number_float_t v, const json::string_t& /*text*/) { return Put(json(v)); }
  bool string(json::string_t& v) { return Put(json(std::move(v))); }
  bool binary(json::binary_t& v) { return Put(json::binary(std::move(v))); }  // not in JSON text
  bool start_object(std::size_t /*size*/) { return Open(json::value_t::object); }
  bool start_array(std::size_t /*size*/) { return Open(json::value_t::array); }
  bool end_object() { return Close(); }
  bool end_array() { return Close(); }
  bool key(json::string_t& k) {
    Frame& f = stack_.back();
    auto& members = f.value->get_ref<json::object_t&>();
    const auto [it, inserted] = members.emplace(k, nullptr);
    if (!inserted) {
      Fail(Child(PathOf(stack_.size() - 1), k), "duplicate_key",
           "key " + Quote(k) + " appears more than once in the same object");
    }
    f.member = &it->second;
    f.key = &it->first;
    return true;
  }
  bool parse_error(std::size_t /*position*/, const std::string& /*token*/, const json::exception& e) {
    // 406: a number literal overflows a double (e.g. 1e999), i.e. it would be +-inf.
    if (e.id == 406) {
      Fail(NextPath(), "not_finite", std::string("number overflows a double: ") + e.what());
    }
    Fail("", "invalid_json", std::string("not valid JSON: ") + e.what());
  }

 private:
  struct Frame {
    json* value = nullptr;             // the open object or array
    json* member = nullptr;            // object: where the value of the current key goes
    const std::string* key = nullptr;  // object: the current key
    std::size_t index = 0;             // array: index of the next element
  };

  // Stores the next value where it belongs and returns where it is.
  json* Slot(json&& v) {
    if (stack_.size() > static_cast<std::size_t>(kMaxDepth)) {
      Fail(NextPath(), "invalid_json", "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
    }
    if (++values_ > kMaxMissionValues) {
      Fail("", "too_large",
           "more than " + std::to_string(kMaxMissionValues) + " JSON values; no valid mission has that many");
    }
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = stack_.back();
    if (f.value->is_array()) {
      auto& elements = f.value->get_ref<json::array_t&>();
      if (elements.size() >= static_cast<std::size_t>(kMaxWaypoints)) TooLong();
      elements.push_back(std::move(v));
      ++f.index;
      return &elements.back();
    }
    *f.member = std::move(v);
    return f.member;
  }
  bool Put(json&& v) {
    (void)Slot(std::move(v));
    return true;
  }
  bool Open(json::value_t type) {
    json* v = Slot(json(type));
    stack_.push_back(Frame{v});
    return true;
  }
  bool Close() {
    stack_.pop_back();
    return true;
  }

  // An array longer than the longest the format has (waypoints): the rule ParseMission would
  // give for the arrays it knows, "too_large" for any other.
  [[noreturn]] void TooLong() const {
    const std::string p = PathOf(stack_.size() - 1);
    const std::string more = "more than " + std::to_string(kMaxWaypoints) + " elements";
    if (p == "/formation/slots" || p == "/formation/follower_ids") {
      Fail(p, "too_many_agents", more + "; at most " + std::to_string(kMaxAgents) + " agents");
    }
    if (p == "/trajectory/waypoints") {
      Fail(p, "out_of_range", more + "; expected 2 to " + std::to_string(kMaxWaypoints) + " waypoints");
    }
    Fail(p, "too_large", "an array of " + more + "; no key of the format takes one");
  }

  // JSON pointer of the container stack_[level].
  std::string PathOf(std::size_t level) const {
    std::string p;
    for (std::size_t i = 0; i < level; ++i) {
      const Frame& f = stack_[i];
      p = f.value->is_array() ? Child(p, f.index - 1) : Child(p, *f.key);
    }
    return p;
  }
  // JSON pointer of the value about to be parsed.
  std::string NextPath() const {
    if (stack_.empty()) return "";
    const Frame& f = stack_.back();
    const std::string p = PathOf(stack_.size() - 1);
    if (f.value->is_array()) return Child(p, f.index);
    return f.key != nullptr ? Child(p, *f.key) : p;
  }

  json root_;
  std::vector<Frame> stack_;
  std::size_t values_ = 0;
};

}  // namespace

Mission ParseMissionText(std::string_view text) {
  if (text.size() > kMaxMissionTextBytes) {
    Fail("", "too_large",
         "the mission text has " + std::to_string(text.size()) + " bytes; allowed: at most " +
             std::to_string(kMaxMissionTextBytes));
  }
  TextParser parser;
  (void)json::sax_parse(text.begin(), text.end(), &parser);
  return ParseMission(parser.Take());
}

}  // namespace swarm::core
