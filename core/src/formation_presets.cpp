// The `grid` and `rings` preset layouts (formation_presets.hpp; MATH.md §7 "Presets for
// large formations"). O(n), no input checks: the parser validates n, spacing and columns.
#include "swarm/core/formation_presets.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "swarm/core/types.hpp"

namespace swarm::core {

int GridDefaultColumns(int n) {
  int c = 1;
  while (c * c < n) ++c;  // exact ceil(sqrt(n)), no floating-point rounding
  return c;
}

std::vector<Vec2> GridOffsets(int n, double spacing_m, int columns) {
  std::vector<Vec2> out;
  out.reserve(static_cast<std::size_t>(n > 0 ? n : 0));
  for (int i = 0; i < n; ++i) {
    const int row = i / columns;  // 0-based
    const int col = i % columns;
    const int in_row = std::min(columns, n - row * columns);  // followers in this row
    const double y = (0.5 * (in_row - 1) - col) * spacing_m;
    out.emplace_back(-(row + 1) * spacing_m, y);
  }
  return out;
}

int RingCapacity(int k) { return static_cast<int>(std::floor(2.0 * kPi * k)); }

std::vector<Vec2> RingsOffsets(int n, double spacing_m) {
  std::vector<Vec2> out;
  out.reserve(static_cast<std::size_t>(n > 0 ? n : 0));
  for (int k = 1; static_cast<int>(out.size()) < n; ++k) {
    const int m = std::min(RingCapacity(k), n - static_cast<int>(out.size()));
    const double r = k * spacing_m;
    for (int j = 0; j < m; ++j) {
      const double a = 2.0 * kPi * j / m;
      out.emplace_back(r * std::cos(a), r * std::sin(a));
    }
  }
  return out;
}

}  // namespace swarm::core
