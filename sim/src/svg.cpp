// Number formatting and XML escaping for the SVG primitives (svg.hpp).
#include "svg.hpp"

#include <array>
#include <charconv>
#include <string>
#include <string_view>
#include <system_error>

namespace swarm::sim::detail {

// --- Number formatting (locale independent, deterministic) ------------------------------

/// Fixed-point text with `decimals` digits; "-0.00" becomes "0.00".
std::string Fixed(double v, int decimals) {
  std::array<char, 64> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, decimals);
  if (r.ec != std::errc{}) return "0";
  std::string s(buf.data(), r.ptr);
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string Px(double v) { return Fixed(v, 2); }

std::string XmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace swarm::sim::detail
