// Figures made of 2-D panels (plot_figure.hpp).
#include "plot_figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "svg.hpp"

namespace swarm::sim::detail {

// --- A small SVG plotting helper ----------------------------------------------------------

const char* ColorOf(std::size_t agent_index) { return kPalette[agent_index % kPalette.size()]; }

namespace {

/// Indices of at most kMaxPoints samples that keep the shape: first, last, and per bucket the
/// minimum and maximum of y (so chattering and peaks stay visible).
std::vector<std::size_t> Decimate(const std::vector<double>& y) {
  const std::size_t n = y.size();
  std::vector<std::size_t> idx;
  if (n <= kMaxPoints) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  const std::size_t buckets = (kMaxPoints - 2) / 2;
  idx.reserve(kMaxPoints);
  idx.push_back(0);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t lo = 1 + b * (n - 2) / buckets;
    const std::size_t hi = 1 + (b + 1) * (n - 2) / buckets;
    if (lo >= hi) continue;
    std::size_t imin = lo, imax = lo;
    for (std::size_t i = lo; i < hi; ++i) {
      if (y[i] < y[imin]) imin = i;
      if (y[i] > y[imax]) imax = i;
    }
    idx.push_back(std::min(imin, imax));
    if (imin != imax) idx.push_back(std::max(imin, imax));
  }
  idx.push_back(n - 1);
  return idx;
}

}  // namespace

NiceAxis MakeAxis(double lo, double hi, int target_ticks) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
    lo = 0.0;
    hi = 1.0;
  }
  const double mag0 = std::max(std::abs(lo), std::abs(hi));
  if (!(hi - lo > 1e-9 * std::max(mag0, 1e-300)) || hi - lo < 1e-12) {
    const double pad = mag0 > 1e-12 ? 0.1 * mag0 : 1.0;
    lo -= pad;
    hi += pad;
  }
  NiceAxis a;
  const double raw = (hi - lo) / target_ticks;
  if (!std::isfinite(raw) || raw <= 0.0) return a;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  const double nice = r < 1.5 ? 1.0 : (r < 3.0 ? 2.0 : (r < 7.0 ? 5.0 : 10.0));
  a.step = nice * mag;
  // Data within 2 % of a step beyond a tick does not cost a whole extra step (a climb from
  // z = -1e-5 m starts the axis at 0, not at -step).
  const double k_lo = std::floor(lo / a.step + 0.02);
  const double k_hi = std::ceil(hi / a.step - 0.02);
  a.lo = k_lo * a.step;
  a.hi = k_hi * a.step;
  a.decimals = std::max(0, static_cast<int>(-std::floor(std::log10(a.step) + 1e-9)));
  for (double k = k_lo; k <= k_hi + 0.5; k += 1.0) a.ticks.push_back(k * a.step);
  return a;
}

namespace {

void DrawPanel(Svg& svg, const Panel& p, double ox, double oy) {
  const double x0 = ox + kMarginL, y0 = oy + kMarginT;
  const double w = kPanelW - kMarginL - kMarginR, h = kPanelH - kMarginT - kMarginB;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (const Series& s : p.series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      xmin = std::min(xmin, s.x[i]);
      xmax = std::max(xmax, s.x[i]);
      ymin = std::min(ymin, s.y[i]);
      ymax = std::max(ymax, s.y[i]);
    }
  }
  NiceAxis ax = MakeAxis(xmin, xmax, 8);
  if (std::isfinite(xmin) && xmax > xmin) {  // time axes: the data range, ticks inside it
    ax.lo = xmin;
    ax.hi = xmax;
    std::erase_if(ax.ticks, [&](double t) { return t < xmin - 1e-9 * ax.step || t > xmax + 1e-9 * ax.step; });
  }
  const NiceAxis ay = MakeAxis(ymin, ymax, 5);
  auto X = [&](double v) { return x0 + (v - ax.lo) / (ax.hi - ax.lo) * w; };
  auto Y = [&](double v) { return y0 + h - (v - ay.lo) / (ay.hi - ay.lo) * h; };

  for (const double t : ay.ticks) {
    svg.Line(x0, Y(t), x0 + w, Y(t), "#e6e6e6", 0.8);
    svg.Line(x0 - 4.0, Y(t), x0, Y(t), "black", 1.0);
    svg.Text(x0 - 7.0, Y(t) + 4.0, Fixed(t, ay.decimals), "end", 11);
  }
  for (const double t : ax.ticks) {
    svg.Line(X(t), y0, X(t), y0 + h, "#e6e6e6", 0.8);
    svg.Line(X(t), y0 + h, X(t), y0 + h + 4.0, "black", 1.0);
    svg.Text(X(t), y0 + h + 17.0, Fixed(t, ax.decimals), "middle", 11);
  }
  if (ay.lo < 0.0 && ay.hi > 0.0) svg.Line(x0, Y(0.0), x0 + w, Y(0.0), "#b0b0b0", 0.8);
  svg.Rect(x0, y0, w, h, "black", "none");
  if (!p.title.empty()) svg.Text(x0 + w / 2.0, y0 - 8.0, p.title, "middle", 13);
  svg.Text(x0 + w / 2.0, y0 + h + 36.0, p.x_label, "middle");
  svg.Text(ox + 18.0, y0 + h / 2.0, p.y_label, "middle", 12, -90.0);

  std::vector<std::pair<double, double>> pts;
  for (const Series& s : p.series) {
    pts.clear();
    for (const std::size_t i : Decimate(s.y)) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      pts.emplace_back(X(s.x[i]), Y(s.y[i]));
    }
    svg.Polyline(pts, s.color, 1.3, s.dashed);
  }
}

}  // namespace

/// Panels in a grid (row-major, `cols` wide), a title on top, the legend on the right.
std::string RenderFigure(std::string_view title, const std::vector<Panel>& panels, int cols,
                         const std::vector<LegendEntry>& legend) {
  const auto ncols = static_cast<std::size_t>(std::max(cols, 1));
  const std::size_t rows = (panels.size() + ncols - 1) / ncols;
  const double W = static_cast<double>(ncols) * kPanelW + kLegendW;
  const double H = kTitleH + static_cast<double>(rows) * kPanelH + 10.0;
  Svg svg(W, std::max(H, kTitleH + 24.0 + 18.0 * static_cast<double>(legend.size())));
  svg.Text(W / 2.0, 22.0, title, "middle", 15);
  for (std::size_t i = 0; i < panels.size(); ++i) {
    DrawPanel(svg, panels[i], static_cast<double>(i % ncols) * kPanelW,
              kTitleH + static_cast<double>(i / ncols) * kPanelH);
  }
  svg.Legend(static_cast<double>(ncols) * kPanelW + 10.0, kTitleH + kMarginT + 8.0, legend);
  return svg.Finish();
}

}  // namespace swarm::sim::detail
