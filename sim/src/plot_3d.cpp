// The 3-D figure of the paths with formation snapshots (plots.hpp).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "plot_figure.hpp"
#include "plots.hpp"
#include "svg.hpp"
#include "swarm/core/types.hpp"

namespace swarm::sim::detail {

namespace {

using core::Vec3;

// --- 3-D view -------------------------------------------------------------------------------

/// Oblique view of a box normalised to [0,1] x [0,1] x [0,kZBox] (as 3-D plotting tools do,
/// so a flat path still reads), camera azimuth -60 deg, elevation 25 deg.
class View3d {
 public:
  View3d(const NiceAxis& x, const NiceAxis& y, const NiceAxis& z, double ox, double oy, double w, double h)
      : x_(x), y_(y), z_(z) {
    const double az = -60.0 * core::kPi / 180.0, el = 25.0 * core::kPi / 180.0;
    ru_ = {-std::sin(az), std::cos(az), 0.0};
    rv_ = {-std::sin(el) * std::cos(az), -std::sin(el) * std::sin(az), std::cos(el)};
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (int c = 0; c < 8; ++c) {
      const Vec3 b((c & 1) != 0 ? 1.0 : 0.0, (c & 2) != 0 ? 1.0 : 0.0, (c & 4) != 0 ? kZBox : 0.0);
      umin = std::min(umin, b.dot(ru_));
      umax = std::max(umax, b.dot(ru_));
      vmin = std::min(vmin, b.dot(rv_));
      vmax = std::max(vmax, b.dot(rv_));
    }
    scale_ = std::min(w / (umax - umin), h / (vmax - vmin));
    cu_ = ox + w / 2.0 - scale_ * (umin + umax) / 2.0;
    cv_ = oy + h / 2.0 + scale_ * (vmin + vmax) / 2.0;
  }
  [[nodiscard]] Vec3 Box(const Vec3& p) const {
    return {(p.x() - x_.lo) / (x_.hi - x_.lo), (p.y() - y_.lo) / (y_.hi - y_.lo),
            kZBox * (p.z() - z_.lo) / (z_.hi - z_.lo)};
  }
  [[nodiscard]] std::pair<double, double> ScreenOfBox(const Vec3& b) const {
    return {cu_ + scale_ * b.dot(ru_), cv_ - scale_ * b.dot(rv_)};
  }
  [[nodiscard]] std::pair<double, double> Screen(const Vec3& p) const { return ScreenOfBox(Box(p)); }
  /// Screen-right direction in box coordinates; its sign tells which walls are far.
  [[nodiscard]] const Vec3& ru() const { return ru_; }

  static constexpr double kZBox = 0.8;

 private:
  NiceAxis x_, y_, z_;
  Vec3 ru_, rv_;
  double scale_ = 1.0, cu_ = 0.0, cv_ = 0.0;
};

std::vector<std::size_t> StrideDecimate(std::size_t n) {
  std::vector<std::size_t> idx;
  const std::size_t stride = n <= kMaxPoints ? 1 : (n + kMaxPoints - 2) / (kMaxPoints - 1);
  for (std::size_t i = 0; i < n; i += stride) idx.push_back(i);
  if (n > 0 && idx.back() != n - 1) idx.push_back(n - 1);
  return idx;
}

}  // namespace

std::string Trajectories3dPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  // The leader's reference path: the mission leader's p_ref.
  const AgentTrack* leader = nullptr;
  for (const AgentTrack& t : tracks) {
    if (t.id == rec.mission.leader_id) leader = &t;
  }
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  auto grow = [&](const Vec3& p) {
    if (!p.allFinite()) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const AgentTrack& t : tracks) {
    for (const TelemetryRecord* r : t.r) grow(r->s.p_W);
  }
  if (leader != nullptr) {
    for (const TelemetryRecord* r : leader->r) grow(r->s.p_ref_W);
  }
  const NiceAxis ax = MakeAxis(lo.x(), hi.x(), 5), ay = MakeAxis(lo.y(), hi.y(), 5), az = MakeAxis(lo.z(), hi.z(), 5);

  const double W = kPanelW + kLegendW + 80.0, H = 640.0;
  Svg svg(W, H);
  svg.Text(W / 2.0, 22.0, FigureTitle(rec, "3-D trajectories with formation snapshots"), "middle", 15);
  const View3d view(ax, ay, az, 70.0, 50.0, W - kLegendW - 140.0, H - 120.0);

  // The box: floor grid, two far walls, tick labels on the near edges.
  const Vec3 ru = view.ru();
  // ru = (-sin az, cos az, 0): the camera is on the +x side when cos az > 0, -y when sin az < 0.
  const double far_x = ru.y() > 0.0 ? 0.0 : 1.0;
  const double far_y = ru.x() > 0.0 ? 1.0 : 0.0;
  const double near_x = 1.0 - far_x, near_y = 1.0 - far_y;
  const double zt = View3d::kZBox;
  auto seg = [&](const Vec3& a, const Vec3& b, std::string_view color, double width) {
    const auto [x1, y1] = view.ScreenOfBox(a);
    const auto [x2, y2] = view.ScreenOfBox(b);
    svg.Line(x1, y1, x2, y2, color, width);
  };
  auto frac = [](const NiceAxis& a, double v) { return (v - a.lo) / (a.hi - a.lo); };
  for (const double t : ax.ticks) {
    const double f = frac(ax, t);
    seg({f, 0, 0}, {f, 1, 0}, "#e0e0e0", 0.8);
    seg({f, far_y, 0}, {f, far_y, zt}, "#e0e0e0", 0.8);
    const auto [tx, ty] = view.ScreenOfBox({f, near_y + (near_y > 0.5 ? 0.06 : -0.06), 0});
    svg.Text(tx, ty + 12.0, Fixed(t, ax.decimals), "middle", 10);
  }
  for (const double t : ay.ticks) {
    const double f = frac(ay, t);
    seg({0, f, 0}, {1, f, 0}, "#e0e0e0", 0.8);
    seg({far_x, f, 0}, {far_x, f, zt}, "#e0e0e0", 0.8);
    const auto [tx, ty] = view.ScreenOfBox({near_x + (near_x > 0.5 ? 0.06 : -0.06), f, 0});
    svg.Text(tx, ty + 12.0, Fixed(t, ay.decimals), "middle", 10);
  }
  for (const double t : az.ticks) {
    const double f = zt * frac(az, t);
    seg({0, far_y, f}, {1, far_y, f}, "#e0e0e0", 0.8);
    seg({far_x, 0, f}, {far_x, 1, f}, "#e0e0e0", 0.8);
  }
  // Box edges: floor outline and the far vertical edges.
  seg({0, 0, 0}, {1, 0, 0}, "#555555", 1.0);
  seg({1, 0, 0}, {1, 1, 0}, "#555555", 1.0);
  seg({1, 1, 0}, {0, 1, 0}, "#555555", 1.0);
  seg({0, 1, 0}, {0, 0, 0}, "#555555", 1.0);
  seg({far_x, far_y, 0}, {far_x, far_y, zt}, "#555555", 1.0);
  seg({far_x, near_y, 0}, {far_x, near_y, zt}, "#555555", 1.0);
  seg({near_x, far_y, 0}, {near_x, far_y, zt}, "#555555", 1.0);
  // z ticks on whichever side vertical edge lies leftmost on screen.
  const Vec3 side1(far_x, near_y, 0.0), side2(near_x, far_y, 0.0);
  const Vec3 zedge = view.ScreenOfBox(side1).first < view.ScreenOfBox(side2).first ? side1 : side2;
  for (const double t : az.ticks) {
    const auto [tx, ty] = view.ScreenOfBox({zedge.x(), zedge.y(), zt * frac(az, t)});
    svg.Text(tx - 8.0, ty + 4.0, Fixed(t, az.decimals), "end", 10);
  }
  {
    const auto [lx, ly] = view.ScreenOfBox({0.5, near_y + (near_y > 0.5 ? 0.2 : -0.2), 0});
    svg.Text(lx, ly + 14.0, "x [m]", "middle");
    const auto [mx, my] = view.ScreenOfBox({near_x + (near_x > 0.5 ? 0.2 : -0.2), 0.5, 0});
    svg.Text(mx, my + 14.0, "y [m]", "middle");
    const auto [zx2, zy2] = view.ScreenOfBox({zedge.x(), zedge.y(), zt / 2.0});
    svg.Text(zx2 - 48.0, zy2, "z [m]", "middle", 12, -90.0);
  }

  // Paths: the leader reference (dashed), then each agent.
  std::vector<std::pair<double, double>> pts;
  auto path = [&](const AgentTrack& t, bool reference, std::string_view color, double width) {
    pts.clear();
    for (const std::size_t i : StrideDecimate(t.r.size())) {
      const Vec3& p = reference ? t.r[i]->s.p_ref_W : t.r[i]->s.p_W;
      if (p.allFinite()) pts.push_back(view.Screen(p));
    }
    svg.Polyline(pts, color, width, reference);
  };
  if (leader != nullptr) path(*leader, true, "#000000", 1.2);
  for (std::size_t i = 0; i < tracks.size(); ++i) path(tracks[i], false, ColorOf(i), 1.3);

  // Formation snapshots at 5 instants: the agents present in a log tick, joined in
  // agent_ids order (leader first, then the slots).
  std::vector<std::pair<std::size_t, std::size_t>> ticks;  // [begin, end) into rec.records
  for (std::size_t i = 0; i < rec.records.size();) {
    std::size_t j = i + 1;
    while (j < rec.records.size() && rec.records[j].s.t_s == rec.records[i].s.t_s) ++j;
    ticks.emplace_back(i, j);
    i = j;
  }
  std::map<int, std::size_t> color_index;
  for (std::size_t i = 0; i < tracks.size(); ++i) color_index.emplace(tracks[i].id, i);
  constexpr int kSnapshots = 5;
  std::size_t last_tick = ticks.size();
  for (int k = 0; k < kSnapshots && !ticks.empty(); ++k) {
    const auto ti = static_cast<std::size_t>(
        std::llround(static_cast<double>(k) * static_cast<double>(ticks.size() - 1) / (kSnapshots - 1)));
    if (ti == last_tick) continue;
    last_tick = ti;
    std::vector<const TelemetryRecord*> at;
    for (std::size_t r = ticks[ti].first; r < ticks[ti].second; ++r) at.push_back(&rec.records[r]);
    std::stable_sort(at.begin(), at.end(), [&](const TelemetryRecord* a, const TelemetryRecord* b) {
      return color_index[a->s.agent_id] < color_index[b->s.agent_id];
    });
    pts.clear();
    for (const TelemetryRecord* r : at) {
      if (r->s.p_W.allFinite()) pts.push_back(view.Screen(r->s.p_W));
    }
    if (pts.size() >= 2) svg.Polygon(pts, "#444444", "#888888", 0.18);
    for (const TelemetryRecord* r : at) {
      if (!r->s.p_W.allFinite()) continue;
      const auto [px, py] = view.Screen(r->s.p_W);
      const bool is_leader = r->s.agent_id == rec.mission.leader_id;
      svg.Circle(px, py, is_leader ? 4.5 : 3.2, ColorOf(color_index[r->s.agent_id]));
    }
    if (!pts.empty()) {
      svg.Text(pts.front().first + 8.0, pts.front().second - 8.0, "t = " + Fixed(at.front()->s.t_s, 1) + " s", "start",
               10);
    }
  }

  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"leader reference", "#000000", true, false});
  legend.push_back({"formation snapshot", "#888888", false, true});
  svg.Legend(W - kLegendW - 20.0, 70.0, legend);
  return svg.Finish();
}

}  // namespace swarm::sim::detail
