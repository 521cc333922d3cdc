#include "prometheus_writer.hpp"

namespace swarm::server::prometheus {

void Writer::Family(std::string_view name, std::string_view type, std::string_view help) {
  out_ << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

}  // namespace swarm::server::prometheus
