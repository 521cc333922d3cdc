// Private to mission_server/src: a small writer of the Prometheus text format (version
// 0.0.4), shared by both parts of GET /metrics: the service's metrics (prometheus_text.cpp)
// and the HTTP layer's (http_metrics.cpp). Values and label values are written as an
// std::ostream writes them; label values are not escaped (they are names and numbers).
#pragma once

#include <ostream>
#include <sstream>
#include <string>
#include <string_view>

namespace swarm::server::prometheus {

class Writer {
 public:
  explicit Writer(std::ostream& out) : out_(out) {}

  /// The head of a metric family: "# HELP <name> <help>\n# TYPE <name> <type>\n".
  void Family(std::string_view name, std::string_view type, std::string_view help);

  /// One sample: "<name>{<labels>} <value>\n", or "<name> <value>\n" without labels.
  template <typename T>
  void Sample(std::string_view name, std::string_view labels, const T& value) {
    out_ << name;
    if (!labels.empty()) out_ << '{' << labels << '}';
    out_ << ' ' << value << '\n';
  }

  /// A family of one sample without labels.
  template <typename T>
  void Metric(std::string_view name, std::string_view type, std::string_view help, const T& value) {
    Family(name, type, help);
    Sample(name, "", value);
  }

 private:
  std::ostream& out_;
};

/// One label: key="value", for Writer::Sample (join several with ',').
template <typename T>
std::string Label(std::string_view key, const T& value) {
  std::ostringstream o;
  o << key << "=\"" << value << '"';
  return o.str();
}

}  // namespace swarm::server::prometheus
