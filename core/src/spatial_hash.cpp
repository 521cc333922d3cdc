// FirstTooClose (spatial_hash.hpp): a spatial hash over cells of the minimum distance.
#include "swarm/core/spatial_hash.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "swarm/core/types.hpp"

namespace swarm::core {

namespace {

constexpr std::size_t kNone = static_cast<std::size_t>(-1);

// A cell's three indices packed 21 bits each. Packing wraps far cells onto the same key; that
// only adds comparisons (distances are always computed), it never hides a neighbour.
std::uint64_t Key(std::int64_t x, std::int64_t y, std::int64_t z) {
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;
  const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v) & kMask; };
  return u(x) | (u(y) << 21) | (u(z) << 42);
}

std::uint64_t Mix(std::uint64_t z) {  // splitmix64's finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Open addressing, linear probing, at most half full: per occupied cell its key and the last
// point put in it. Flat arrays, so a lookup touches one or two cache lines (std::unordered_map's
// nodes made the time per lookup double from 128 to 1024 points).
class CellTable {
 public:
  explicit CellTable(std::size_t points) {
    std::size_t cap = 16;
    while (cap < 2 * points) cap *= 2;
    keys_.assign(cap, 0);
    last_.assign(cap, kNone);
    mask_ = cap - 1;
  }
  // Where key is, or the empty slot where it would go.
  std::size_t Find(std::uint64_t key) const {
    std::size_t h = static_cast<std::size_t>(Mix(key)) & mask_;
    while (last_[h] != kNone && keys_[h] != key) h = (h + 1) & mask_;
    return h;
  }
  [[nodiscard]] std::size_t Last(std::uint64_t key) const { return last_[Find(key)]; }
  // Makes point i the last of its cell; returns the previous last (kNone for a new cell).
  std::size_t Put(std::uint64_t key, std::size_t i) {
    const std::size_t h = Find(key);
    const std::size_t prev = last_[h];
    keys_[h] = key;
    last_[h] = i;
    return prev;
  }

 private:
  std::vector<std::uint64_t> keys_;
  std::vector<std::size_t> last_;
  std::size_t mask_ = 0;
};

}  // namespace

std::optional<TooClose> FirstTooClose(std::span<const Vec3> points, double min_distance_m, std::size_t* pairs_tested) {
  // A cell a little larger than the distance: two points closer than min_distance_m differ by
  // less than one cell on every axis even after the rounding of p / cell, so they always lie
  // in neighbouring cells.
  const double cell = min_distance_m * (1.0 + 1e-9);
  const auto index = [cell](double v) { return static_cast<std::int64_t>(std::floor(v / cell)); };
  CellTable table(points.size());
  std::vector<std::size_t> next(points.size(), kNone);  // the point put in the same cell before
  std::size_t tested = 0;
  std::optional<TooClose> found;
  for (std::size_t i = 0; i < points.size() && !found; ++i) {
    const std::int64_t cx = index(points[i].x());
    const std::int64_t cy = index(points[i].y());
    const std::int64_t cz = index(points[i].z());
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          for (std::size_t k = table.Last(Key(cx + dx, cy + dy, cz + dz)); k != kNone; k = next[k]) {
            ++tested;
            const double d = (points[i] - points[k]).norm();
            if (d < min_distance_m && (!found || k < found->k)) found = TooClose{i, k, d};
          }
        }
      }
    }
    next[i] = table.Put(Key(cx, cy, cz), i);
  }
  if (pairs_tested != nullptr) *pairs_tested = tested;
  return found;
}

}  // namespace swarm::core
