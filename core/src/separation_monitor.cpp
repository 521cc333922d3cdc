// SeparationMonitor (separation_monitor.hpp; MATH.md §9 "Separation"): per sample, each live
// agent looks for the other agents nearer than r_i = max(threshold, its flight minimum so
// far) in a grid of cells. Only those can change a result: the agent's own minimum (only a
// nearer agent lowers it), the flight's closest pair (it is the smallest agent minimum) and
// the pairs below the threshold. The cell is the largest r_i up to twice their median, so
// most agents look at their 27 neighbouring cells; an agent whose r_i spans more cells than there are agents (its
// first sample, r_i infinite, or one far from the others) compares itself with every agent.
#include "swarm/core/separation_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "cell_table.hpp"

namespace swarm::core {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The table is per thread and reused: it only holds indices of the current sample.
cells::CellTable& Table() {
  thread_local cells::CellTable t;
  return t;
}

}  // namespace

SeparationMonitor::SeparationMonitor(std::vector<int> ids, double threshold_m, double dt_s)
    : ids_(std::move(ids)), dt_(dt_s) {
  r_.threshold_m = threshold_m;
  r_.min_m = kInf;
  r_.agent_min_m.assign(ids_.size(), kInf);
}

void SeparationMonitor::Add(double t_s, std::span<const Vec3> p, const std::vector<bool>& alive,
                            std::vector<SeparationEpisode>* episodes, int steps) {
  const std::size_t n = std::min({ids_.size(), p.size(), alive.size()});
  const double limit = r_.threshold_m;
  live_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (alive[i]) live_.push_back(i);
  }
  const std::size_t m = live_.size();
  radius_.resize(m);
  best_d_.assign(m, kInf);
  best_k_.assign(m, cells::kNone);
  below_.clear();
  below_d_.clear();
  tested_ = 0;

  // The cell: the largest finite search radius up to twice their median (the threshold if
  // none is finite yet), so that every agent but the far ones looks at 27 cells.
  std::size_t finite = 0;
  for (std::size_t j = 0; j < m; ++j) {
    radius_[j] = std::max(limit, r_.agent_min_m[live_[j]]);
    if (std::isfinite(radius_[j])) best_d_[finite++] = radius_[j];  // best_d_ as scratch
  }
  double cell = limit;
  if (finite > 0) {
    const auto mid = best_d_.begin() + static_cast<std::ptrdiff_t>(finite / 2);
    std::nth_element(best_d_.begin(), mid, best_d_.begin() + static_cast<std::ptrdiff_t>(finite));
    const double median = *mid;
    cell = std::max(limit, median);
    for (std::size_t f = 0; f < finite; ++f) {
      if (best_d_[f] <= 2.0 * median) cell = std::max(cell, best_d_[f]);
    }
  }
  std::fill(best_d_.begin(), best_d_.end(), kInf);
  cell = std::max(cell, 1e-9) * (1.0 + 1e-9);  // two points nearer than K cells differ by <= K indices

  cells::CellTable& table = Table();
  table.Reset(m);
  next_.assign(m, cells::kNone);
  for (std::size_t j = 0; j < m; ++j) {
    const Vec3& q = p[live_[j]];
    next_[j] =
        table.Put(cells::Key(cells::Index(q.x(), cell), cells::Index(q.y(), cell), cells::Index(q.z(), cell)), j);
  }

  // Agent j against candidate c: squared distances first (a margin of 1e-12 keeps every
  // pair that the exact test, on the same norm() as SeparationMetrics, would keep).
  const auto consider = [&](std::size_t j, std::size_t c, double r2) __attribute__((always_inline)) {
    const std::size_t i = live_[j], k = live_[c];
    const Vec3 delta = p[i] - p[k];
    if (delta.squaredNorm() > r2) return;
    const double d = delta.norm();
    if (!(d < radius_[j])) return;
    if (d < best_d_[j] || (d == best_d_[j] && k < best_k_[j])) {
      best_d_[j] = d;
      best_k_[j] = k;
    }
    if (d < limit && i < k) {
      below_.emplace_back(i, k);
      below_d_.push_back(d);
    }
  };
  const double max_reach = std::cbrt(static_cast<double>(m));  // (2K + 1)^3 cells < m agents
  for (std::size_t j = 0; j < m; ++j) {
    const double span = radius_[j] / cell;
    const double reach = std::ceil(span);
    const double r2 = std::isfinite(radius_[j]) ? radius_[j] * radius_[j] * (1.0 + 1e-12) : radius_[j];
    if (!(2.0 * reach + 1.0 < max_reach)) {
      tested_ += m - 1;
      for (std::size_t c = 0; c < m; ++c) {
        if (c != j) consider(j, c, r2);
      }
      continue;
    }
    const auto kk = static_cast<std::int64_t>(reach);
    const Vec3& q = p[live_[j]];
    const std::int64_t cx = cells::Index(q.x(), cell), cy = cells::Index(q.y(), cell), cz = cells::Index(q.z(), cell);
    for (std::int64_t dx = -kk; dx <= kk; ++dx) {
      for (std::int64_t dy = -kk; dy <= kk; ++dy) {
        for (std::int64_t dz = -kk; dz <= kk; ++dz) {
          for (std::size_t c = table.Last(cells::Key(cx + dx, cy + dy, cz + dz)); c != cells::kNone; c = next_[c]) {
            if (c == j) continue;
            ++tested_;
            consider(j, c, r2);
          }
        }
      }
    }
  }

  // Per agent minimum; the sample's closest pair: the smallest distance, on ties the first
  // pair (i < k) in the order of the ids, as SeparationMetrics's double loop meets it.
  double sample_min = kInf;
  std::pair<std::size_t, std::size_t> pair{cells::kNone, cells::kNone};
  for (std::size_t j = 0; j < m; ++j) {
    if (best_k_[j] == cells::kNone) continue;
    const std::size_t i = live_[j];
    r_.agent_min_m[i] = std::min(r_.agent_min_m[i], best_d_[j]);
    const std::pair<std::size_t, std::size_t> pr{std::min(i, best_k_[j]), std::max(i, best_k_[j])};
    if (best_d_[j] < sample_min || (best_d_[j] == sample_min && pr < pair)) {
      sample_min = best_d_[j];
      pair = pr;
    }
  }
  if (sample_min < r_.min_m) {
    r_.min_m = sample_min;
    r_.id_a = std::min(ids_[pair.first], ids_[pair.second]);
    r_.id_b = std::max(ids_[pair.first], ids_[pair.second]);
    r_.t_s = t_s;
  }
  if (!below_.empty()) r_.time_below_min_s += static_cast<double>(std::max(1, steps)) * dt_;

  // Episodes: new pairs below the threshold start one; a pair in one ends it once it is
  // threshold * (1 + kClearMargin) apart, or one of the two is gone.
  const auto event = [&](std::pair<std::size_t, std::size_t> pr, double d, bool cleared) {
    if (episodes == nullptr) return;
    const int a = ids_[pr.first], b = ids_[pr.second];
    episodes->push_back({std::min(a, b), std::max(a, b), d, t_s, cleared});
  };
  for (auto it = active_.begin(); it != active_.end();) {
    const auto [i, k] = it->first;
    const bool present = i < n && k < n && alive[i] && alive[k];
    const double d = present ? (p[i] - p[k]).norm() : it->second.distance_m;
    if (present && d < limit * (1.0 + kClearMargin)) {
      it->second.distance_m = d;
      ++it;
      continue;
    }
    event(it->first, d, true);
    it = active_.erase(it);
  }
  for (std::size_t b = 0; b < below_.size(); ++b) {
    const auto [it, inserted] = active_.emplace(below_[b], Open{below_d_[b], t_s});
    if (inserted) {
      ++episodes_;
      event(below_[b], below_d_[b], false);
    }
  }
}

std::vector<SeparationEpisode> SeparationMonitor::Active() const {
  std::vector<SeparationEpisode> out;
  for (const auto& [pr, o] : active_) {
    const int a = ids_[pr.first], b = ids_[pr.second];
    out.push_back({std::min(a, b), std::max(a, b), o.distance_m, o.since_s, false});
  }
  return out;
}

}  // namespace swarm::core
