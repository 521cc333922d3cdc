// Private to sim/src: figures made of 2-D panels (axes with nice ticks, series decimated to
// kMaxPoints, the palette, the grid layout with a legend).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "svg.hpp"

namespace swarm::sim::detail {

// --- A small SVG plotting helper ----------------------------------------------------------

inline constexpr std::size_t kMaxPoints = 2000;
inline constexpr std::array<const char*, 10> kPalette{"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                                      "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
inline constexpr std::size_t kMaxLegendAgents = 12;

const char* ColorOf(std::size_t agent_index);

/// Axis range rounded out to "nice" tick steps (1, 2, 5 x 10^k).
struct NiceAxis {
  double lo = 0.0, hi = 1.0, step = 0.2;
  int decimals = 1;
  std::vector<double> ticks;
};

NiceAxis MakeAxis(double lo, double hi, int target_ticks = 5);

struct Series {
  std::string color;
  bool dashed = false;
  std::vector<double> x, y;
};

struct Panel {
  std::string title;
  std::string x_label, y_label;
  std::vector<Series> series;
};

inline constexpr double kPanelW = 720.0, kPanelH = 190.0;
inline constexpr double kMarginL = 78.0, kMarginR = 18.0, kMarginT = 28.0, kMarginB = 44.0;
inline constexpr double kTitleH = 34.0, kLegendW = 190.0;

/// Panels in a grid (row-major, `cols` wide), a title on top, the legend on the right.
std::string RenderFigure(std::string_view title, const std::vector<Panel>& panels, int cols,
                         const std::vector<LegendEntry>& legend);

}  // namespace swarm::sim::detail
