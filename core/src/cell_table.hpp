// Private to core/src: the flat hash table of grid cells behind the spatial hashes
// (spatial_hash.cpp: FirstTooClose; separation_monitor.cpp: SeparationMonitor). Per occupied
// cell its key and the last point put in it; the points of one cell are chained through the
// caller's `next` array.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace swarm::core::cells {

inline constexpr std::size_t kNone = static_cast<std::size_t>(-1);

// A cell's three indices packed 21 bits each. Packing wraps far cells onto the same key; that
// only adds comparisons (distances are always computed), it never hides a neighbour.
inline std::uint64_t Key(std::int64_t x, std::int64_t y, std::int64_t z) {
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;
  const auto u = [](std::int64_t v) { return static_cast<std::uint64_t>(v) & kMask; };
  return u(x) | (u(y) << 21) | (u(z) << 42);
}

inline std::uint64_t Mix(std::uint64_t z) {  // splitmix64's finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// The cell index of a coordinate for cells of `cell` metres.
inline std::int64_t Index(double v, double cell) { return static_cast<std::int64_t>(std::floor(v / cell)); }

// Open addressing, linear probing, at most half full. Flat arrays, so a lookup touches one or
// two cache lines (std::unordered_map's nodes made the time per lookup double from 128 to
// 1024 points).
class CellTable {
 public:
  CellTable() = default;
  explicit CellTable(std::size_t points) { Reset(points); }
  /// Empties the table, sized for `points` points (reuses its memory when it is big enough).
  void Reset(std::size_t points) {
    std::size_t cap = 16;
    while (cap < 2 * points) cap *= 2;
    keys_.assign(cap, 0);
    last_.assign(cap, kNone);
    mask_ = cap - 1;
  }
  // Where key is, or the empty slot where it would go.
  [[nodiscard]] std::size_t Find(std::uint64_t key) const {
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

}  // namespace swarm::core::cells
