// Names of enum values as the mission format and the wire spell them: each enum's table
// stands beside the enum (controller.hpp, trajectory.hpp, plant.hpp, mission.hpp), and
// ToString, the parser and the serializer all read it.
#pragma once

#include <cstddef>
#include <string_view>

namespace swarm::core {

template <typename E>
struct EnumName {
  std::string_view name;
  E value;
};

/// The name of `value` in `table`, or "unknown".
template <typename E, std::size_t N>
constexpr std::string_view NameOf(const EnumName<E> (&table)[N], E value) {
  for (const auto& e : table) {
    if (e.value == value) return e.name;
  }
  return "unknown";
}

}  // namespace swarm::core
