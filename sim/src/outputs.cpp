#include "swarm/sim/outputs.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "swarm/core/mission.hpp"
#include "swarm/flightlog/flightlog.hpp"

namespace swarm::sim {

namespace fs = std::filesystem;

namespace {

using core::Vec3;

// --- Files ------------------------------------------------------------------------------

void EnsureParent(const fs::path& file) {
  const fs::path parent = file.parent_path();
  if (!parent.empty()) fs::create_directories(parent);
}

fs::path TempPath(const fs::path& file) {
  fs::path tmp = file;
  tmp += ".tmp";
  return tmp;
}

/// Writes through `fill(std::ostream&)` into file.tmp, then renames it over file, so a reader
/// never sees a half-written file.
template <class Fill>
void WriteAtomically(const fs::path& file, Fill&& fill) {
  EnsureParent(file);
  const fs::path tmp = TempPath(file);
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open " + tmp.string() + " for writing");
    fill(out);
    out.close();
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
    fs::rename(tmp, file);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

// --- Number formatting (locale independent, deterministic) ------------------------------

/// Shortest text that parses back to exactly v (std::to_chars).
void AppendShortest(std::string& out, double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

template <class Int>
void AppendInt(std::string& out, Int v) {
  std::array<char, 24> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out.append(buf.data(), r.ptr);
}

/// Fixed-point text with `decimals` digits; "-0.00" becomes "0.00".
std::string Fixed(double v, int decimals) {
  std::array<char, 64> buf{};
  const auto r =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::fixed, decimals);
  if (r.ec != std::errc{}) return "0";
  std::string s(buf.data(), r.ptr);
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string Px(double v) { return Fixed(v, 2); }

std::string XmlEscape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// --- Grouping records by agent ----------------------------------------------------------

struct AgentTrack {
  int id = 0;
  std::vector<const TelemetryRecord*> r;
};

/// One track per agent, in agent_ids order (ids only seen in records are appended).
std::vector<AgentTrack> Tracks(const FlightRecording& rec) {
  std::vector<AgentTrack> tracks;
  std::map<int, std::size_t> index;
  for (const int id : rec.agent_ids) {
    if (index.emplace(id, tracks.size()).second) tracks.push_back({id, {}});
  }
  for (const TelemetryRecord& t : rec.records) {
    const int id = t.s.agent_id;
    auto it = index.find(id);
    if (it == index.end()) {
      it = index.emplace(id, tracks.size()).first;
      tracks.push_back({id, {}});
    }
    tracks[it->second].r.push_back(&t);
  }
  return tracks;
}

// --- A small SVG plotting helper ----------------------------------------------------------

constexpr std::size_t kMaxPoints = 2000;
constexpr std::array<const char*, 10> kPalette{"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                               "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                               "#bcbd22", "#17becf"};
constexpr std::size_t kMaxLegendAgents = 12;

const char* ColorOf(std::size_t agent_index) { return kPalette[agent_index % kPalette.size()]; }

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

/// Axis range rounded out to "nice" tick steps (1, 2, 5 x 10^k).
struct NiceAxis {
  double lo = 0.0, hi = 1.0, step = 0.2;
  int decimals = 1;
  std::vector<double> ticks;
};

NiceAxis MakeAxis(double lo, double hi, int target_ticks = 5) {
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

struct LegendEntry {
  std::string label;
  std::string color;
  bool dashed = false;
  bool area = false;  ///< a filled swatch (formation polygon) instead of a line
};

class Svg {
 public:
  Svg(double w, double h) {
    s_ += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Px(w) + "\" height=\"" + Px(h) +
          "\" viewBox=\"0 0 " + Px(w) + " " + Px(h) +
          "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
    s_ +=
        "<rect x=\"0\" y=\"0\" width=\"" + Px(w) + "\" height=\"" + Px(h) + "\" fill=\"white\"/>\n";
  }
  void Line(double x1, double y1, double x2, double y2, std::string_view color, double width,
            bool dashed = false) {
    s_ += "<line x1=\"" + Px(x1) + "\" y1=\"" + Px(y1) + "\" x2=\"" + Px(x2) + "\" y2=\"" + Px(y2) +
          "\" stroke=\"" + std::string(color) + "\" stroke-width=\"" + Fixed(width, 2) + "\"" +
          (dashed ? " stroke-dasharray=\"6,4\"" : "") + "/>\n";
  }
  void Rect(double x, double y, double w, double h, std::string_view stroke,
            std::string_view fill) {
    s_ += "<rect x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" width=\"" + Px(w) + "\" height=\"" +
          Px(h) + "\" fill=\"" + std::string(fill) + "\" stroke=\"" + std::string(stroke) +
          "\"/>\n";
  }
  /// anchor: start | middle | end; rotate: degrees about (x, y).
  void Text(double x, double y, std::string_view text, std::string_view anchor = "start",
            int size = 12, double rotate = 0.0) {
    s_ +=
        "<text x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" text-anchor=\"" + std::string(anchor) + "\"";
    if (size != 12) s_ += " font-size=\"" + std::to_string(size) + "\"";
    if (rotate != 0.0) {
      s_ += " transform=\"rotate(" + Fixed(rotate, 1) + " " + Px(x) + " " + Px(y) + ")\"";
    }
    s_ += ">" + XmlEscape(text) + "</text>\n";
  }
  /// One polyline per series, always (an empty one when no point is finite).
  void Polyline(const std::vector<std::pair<double, double>>& pts, std::string_view color,
                double width, bool dashed) {
    s_ += "<polyline fill=\"none\" stroke=\"" + std::string(color) + "\" stroke-width=\"" +
          Fixed(width, 2) + "\" stroke-linejoin=\"round\"";
    if (dashed) s_ += " stroke-dasharray=\"6,4\"";
    s_ += " points=\"";
    bool first = true;
    for (const auto& [x, y] : pts) {
      if (!first) s_ += ' ';
      first = false;
      s_ += Px(x);
      s_ += ',';
      s_ += Px(y);
    }
    s_ += "\"/>\n";
  }
  void Polygon(const std::vector<std::pair<double, double>>& pts, std::string_view stroke,
               std::string_view fill, double fill_opacity) {
    s_ += "<polygon fill=\"" + std::string(fill) + "\" fill-opacity=\"" + Fixed(fill_opacity, 2) +
          "\" stroke=\"" + std::string(stroke) + "\" stroke-width=\"0.8\" points=\"";
    bool first = true;
    for (const auto& [x, y] : pts) {
      if (!first) s_ += ' ';
      first = false;
      s_ += Px(x) + "," + Px(y);
    }
    s_ += "\"/>\n";
  }
  void Circle(double x, double y, double r, std::string_view fill) {
    s_ += "<circle cx=\"" + Px(x) + "\" cy=\"" + Px(y) + "\" r=\"" + Px(r) + "\" fill=\"" +
          std::string(fill) + "\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
  }
  void Legend(double x, double y, const std::vector<LegendEntry>& entries) {
    double yy = y;
    for (const LegendEntry& e : entries) {
      if (e.area) {
        s_ += "<rect x=\"" + Px(x) + "\" y=\"" + Px(yy - 7.0) +
              "\" width=\"24.00\" height=\"10.00\" fill=\"" + e.color +
              "\" fill-opacity=\"0.25\" stroke=\"#444444\" stroke-width=\"0.8\"/>\n";
      } else if (!e.color.empty()) {
        Line(x, yy - 2.0, x + 24.0, yy - 2.0, e.color, 2.0, e.dashed);
      }
      Text(x + 30.0, yy + 2.0, e.label, "start", 11);
      yy += 18.0;
    }
  }
  std::string Finish() {
    s_ += "</svg>\n";
    return std::move(s_);
  }

 private:
  std::string s_;
};

constexpr double kPanelW = 720.0, kPanelH = 190.0;
constexpr double kMarginL = 78.0, kMarginR = 18.0, kMarginT = 28.0, kMarginB = 44.0;
constexpr double kTitleH = 34.0, kLegendW = 190.0;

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
    std::erase_if(ax.ticks,
                  [&](double t) { return t < xmin - 1e-9 * ax.step || t > xmax + 1e-9 * ax.step; });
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

std::string AgentLabel(const FlightRecording& rec, int id) {
  return "agent " + std::to_string(id) + (id == rec.mission.leader_id ? " (leader)" : "");
}

std::vector<LegendEntry> AgentLegend(const FlightRecording& rec,
                                     const std::vector<AgentTrack>& tracks) {
  std::vector<LegendEntry> l;
  for (std::size_t i = 0; i < tracks.size() && i < kMaxLegendAgents; ++i) {
    l.push_back({AgentLabel(rec, tracks[i].id), ColorOf(i), false, false});
  }
  if (tracks.size() > kMaxLegendAgents) {
    l.push_back(
        {"... " + std::to_string(tracks.size() - kMaxLegendAgents) + " more", "", false, false});
  }
  return l;
}

std::string FigureTitle(const FlightRecording& rec, std::string_view what) {
  return std::string(what) + " - mission '" + rec.mission.name + "'";
}

/// One series per agent of f(record) against time.
template <class F>
Series TimeSeries(const AgentTrack& t, std::size_t agent_index, bool dashed, F&& f) {
  Series s;
  s.color = ColorOf(agent_index);
  s.dashed = dashed;
  s.x.reserve(t.r.size());
  s.y.reserve(t.r.size());
  for (const TelemetryRecord* r : t.r) {
    s.x.push_back(r->s.t_s);
    s.y.push_back(f(*r));
  }
  return s;
}

constexpr double kRadToDeg = 180.0 / core::kPi;

std::string PositionPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 3> kAxis{"x", "y", "z"};
  std::vector<Panel> panels;
  for (int k = 0; k < 3; ++k) {
    Panel p;
    p.title = std::string(kAxis[static_cast<std::size_t>(k)]) + " (solid) and reference (dashed)";
    p.x_label = "t [s]";
    p.y_label = std::string(kAxis[static_cast<std::size_t>(k)]) + " [m]";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(
          TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.p_W[k]; }));
      p.series.push_back(
          TimeSeries(tracks[i], i, true, [k](const TelemetryRecord& r) { return r.s.p_ref_W[k]; }));
    }
    panels.push_back(std::move(p));
  }
  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"reference", "#555555", true, false});
  return RenderFigure(FigureTitle(rec, "Position"), panels, 1, legend);
}

std::string AttitudePlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 3> kAxis{"phi", "theta", "psi"};
  std::vector<Panel> panels;
  for (int k = 0; k < 3; ++k) {
    const std::string name = kAxis[static_cast<std::size_t>(k)];
    Panel p;
    p.title = name + " (solid) and command (dashed)";
    p.x_label = "t [s]";
    p.y_label = name + " [deg]";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) {
        return r.s.euler_rad[k] * kRadToDeg;
      }));
      p.series.push_back(TimeSeries(tracks[i], i, true, [k](const TelemetryRecord& r) {
        return r.s.euler_cmd_rad[k] * kRadToDeg;
      }));
    }
    panels.push_back(std::move(p));
  }
  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"command", "#555555", true, false});
  return RenderFigure(FigureTitle(rec, "Attitude"), panels, 1, legend);
}

std::string FormationErrorPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  Panel p;
  p.title = "|true error|: followers against the actual leader, leader against its reference";
  p.x_label = "t [s]";
  p.y_label = "|e| [m]";
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    p.series.push_back(TimeSeries(tracks[i], i, false,
                                  [](const TelemetryRecord& r) { return r.true_error_m.norm(); }));
  }
  return RenderFigure(FigureTitle(rec, "Formation error"), {p}, 1, AgentLegend(rec, tracks));
}

std::string ControlsPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  static constexpr std::array<const char*, 4> kLabel{"U1 [N]", "u2 [N]", "u3 [N]", "u4 [N m]"};
  static constexpr std::array<const char*, 4> kTitle{"total thrust U1", "roll input u2",
                                                     "pitch input u3", "yaw input u4"};
  std::vector<Panel> panels;
  for (int k = 0; k < 4; ++k) {
    Panel p;
    p.title = kTitle[static_cast<std::size_t>(k)];
    p.x_label = "t [s]";
    p.y_label = kLabel[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(
          TimeSeries(tracks[i], i, false, [k](const TelemetryRecord& r) { return r.s.u[k]; }));
    }
    panels.push_back(std::move(p));
  }
  return RenderFigure(FigureTitle(rec, "Control inputs"), panels, 1, AgentLegend(rec, tracks));
}

std::string SurfacesPlot(const FlightRecording& rec, const std::vector<AgentTrack>& tracks) {
  // Row-major in a 2-column grid: translation on the left, rotation on the right.
  static constexpr std::array<std::size_t, 6> kOrder{0, 3, 1, 4, 2, 5};
  static constexpr std::array<const char*, 6> kName{"s_x",   "s_y",     "s_z",
                                                    "s_phi", "s_theta", "s_psi"};
  std::vector<Panel> panels;
  for (const std::size_t k : kOrder) {
    Panel p;
    p.title = std::string("sliding surface ") + kName[k];
    p.x_label = "t [s]";
    p.y_label = std::string(kName[k]) + " (controller units)";
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      p.series.push_back(TimeSeries(tracks[i], i, false,
                                    [k](const TelemetryRecord& r) { return r.s.surface[k]; }));
    }
    panels.push_back(std::move(p));
  }
  return RenderFigure(FigureTitle(rec, "Sliding surfaces"), panels, 2, AgentLegend(rec, tracks));
}

// --- 3-D view -------------------------------------------------------------------------------

/// Oblique view of a box normalised to [0,1] x [0,1] x [0,kZBox] (as 3-D plotting tools do,
/// so a flat path still reads), camera azimuth -60 deg, elevation 25 deg.
class View3d {
 public:
  View3d(const NiceAxis& x, const NiceAxis& y, const NiceAxis& z, double ox, double oy, double w,
         double h)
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
  [[nodiscard]] std::pair<double, double> Screen(const Vec3& p) const {
    return ScreenOfBox(Box(p));
  }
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
  const NiceAxis ax = MakeAxis(lo.x(), hi.x(), 5), ay = MakeAxis(lo.y(), hi.y(), 5),
                 az = MakeAxis(lo.z(), hi.z(), 5);

  const double W = kPanelW + kLegendW + 80.0, H = 640.0;
  Svg svg(W, H);
  svg.Text(W / 2.0, 22.0, FigureTitle(rec, "3-D trajectories with formation snapshots"), "middle",
           15);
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
    const auto ti = static_cast<std::size_t>(std::llround(
        static_cast<double>(k) * static_cast<double>(ticks.size() - 1) / (kSnapshots - 1)));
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
      svg.Text(pts.front().first + 8.0, pts.front().second - 8.0,
               "t = " + Fixed(at.front()->s.t_s, 1) + " s", "start", 10);
    }
  }

  auto legend = AgentLegend(rec, tracks);
  legend.push_back({"leader reference", "#000000", true, false});
  legend.push_back({"formation snapshot", "#888888", false, true});
  svg.Legend(W - kLegendW - 20.0, 70.0, legend);
  return svg.Finish();
}

// --- CSV ----------------------------------------------------------------------------------

std::vector<std::string> MakeColumns() {
  std::vector<std::string> c = {"t_s", "agent_id", "seq", "role", "status", "leader_id"};
  auto vec3 = [&](const std::string& prefix, const std::string& unit) {
    for (const char* a : {"x", "y", "z"}) c.push_back(prefix + "_" + a + "_" + unit);
  };
  vec3("p", "m");
  vec3("v", "m_s");
  vec3("a_ref", "m_s2");
  for (const char* a : {"phi_rad", "theta_rad", "psi_rad", "yaw_rate_rad_s"}) c.emplace_back(a);
  vec3("omega_b", "rad_s");
  for (int i = 1; i <= 4; ++i) c.push_back("rotor" + std::to_string(i) + "_rad_s");
  for (const char* a : {"u1_n", "u2_n", "u3_n", "u4_n_m", "phi_cmd_rad", "theta_cmd_rad",
                        "psi_cmd_rad", "s_x", "s_y", "s_z", "s_phi", "s_theta", "s_psi"}) {
    c.emplace_back(a);
  }
  vec3("p_ref", "m");
  vec3("error", "m");
  vec3("true_error", "m");
  for (const char* a : {"rotor_saturated", "u_saturated", "leader_samples_rejected"})
    c.emplace_back(a);
  return c;
}

void AppendRow(std::string& out, const TelemetryRecord& r) {
  const core::AgentSample& s = r.s;
  auto num = [&](double v) {
    out += ',';
    AppendShortest(out, v);
  };
  auto vec = [&](const auto& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) num(v[i]);
  };
  AppendShortest(out, s.t_s);
  out += ',';
  AppendInt(out, s.agent_id);
  out += ',';
  AppendInt(out, s.seq);
  out += ',';
  out += core::ToString(s.role);
  out += ',';
  out += core::ToString(s.status);
  out += ',';
  AppendInt(out, s.leader_id);
  vec(s.p_W);
  vec(s.v_W);
  vec(s.a_ref_W);
  vec(s.euler_rad);
  num(s.yaw_rate_rad_s);
  vec(s.omega_B_rad_s);
  vec(s.rotor_rad_s);
  vec(s.u);
  vec(s.euler_cmd_rad);
  for (const double x : s.surface) num(x);
  vec(s.p_ref_W);
  vec(s.error_m);
  vec(r.true_error_m);
  out += s.rotor_saturated ? ",1" : ",0";
  out += s.u_saturated ? ",1" : ",0";
  out += ',';
  AppendInt(out, s.leader_samples_rejected);
  out += '\n';
}

}  // namespace

const std::vector<std::string>& TelemetryCsvColumns() {
  static const std::vector<std::string> kColumns = MakeColumns();
  return kColumns;
}

void WriteTelemetryCsv(const FlightRecording& rec, const fs::path& file) {
  WriteAtomically(file, [&](std::ostream& out) {
    std::string buf;
    const auto& cols = TelemetryCsvColumns();
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (i != 0) buf += ',';
      buf += cols[i];
    }
    buf += '\n';
    for (const TelemetryRecord& r : rec.records) {
      AppendRow(buf, r);
      if (buf.size() > (std::size_t{1} << 20)) {
        out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
        buf.clear();
      }
    }
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  });
}

void WriteFlightLogFile(const FlightRecording& rec, const fs::path& file,
                        std::string_view producer) {
  EnsureParent(file);
  const fs::path tmp = TempPath(file);
  try {
    flightlog::Writer w(tmp);
    flightlog::Header h;
    h.mission_json = core::ToJson(rec.mission).dump();
    h.dt_s = rec.dt_s;
    h.log_period_s = rec.log_period_s;
    h.agent_ids = rec.agent_ids;
    h.producer = std::string(producer);
    w.WriteHeader(h);
    std::map<int, core::AgentStatus> last_status;
    for (const TelemetryRecord& r : rec.records) {
      const auto it = last_status.find(r.s.agent_id);
      if (it != last_status.end() && it->second != r.s.status) {
        const nlohmann::json detail = {{"agent_id", r.s.agent_id},
                                       {"from", core::ToString(it->second)},
                                       {"to", core::ToString(r.s.status)}};
        w.WriteEvent(r.s.t_s, "status_change", detail.dump());
      }
      last_status[r.s.agent_id] = r.s.status;
      w.Write(r.s, &r.true_error_m);
    }
    w.Close();
    fs::rename(tmp, file);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

FlightRecording ReadRecording(const fs::path& file, bool* truncated) {
  flightlog::Reader reader(file);
  const flightlog::Header& h = reader.ReadHeader();
  FlightRecording rec;
  rec.mission = core::ParseMissionText(h.mission_json);
  rec.dt_s = h.dt_s;
  rec.log_period_s = h.log_period_s;
  rec.agent_ids = h.agent_ids;
  flightlog::Record r;
  while (reader.Next(r)) {
    if (r.kind != flightlog::Record::Kind::kState) continue;
    rec.records.push_back({r.state.sample, r.state.true_error_m.value_or(r.state.sample.error_m)});
  }
  if (truncated != nullptr) *truncated = reader.truncated();
  return rec;
}

std::vector<std::string> WritePlots(const FlightRecording& rec, const fs::path& dir) {
  fs::create_directories(dir);
  const std::vector<AgentTrack> tracks = Tracks(rec);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"trajectories_3d.svg", Trajectories3dPlot(rec, tracks)},
      {"position.svg", PositionPlot(rec, tracks)},
      {"attitude.svg", AttitudePlot(rec, tracks)},
      {"formation_error.svg", FormationErrorPlot(rec, tracks)},
      {"controls.svg", ControlsPlot(rec, tracks)},
      {"surfaces.svg", SurfacesPlot(rec, tracks)},
  };
  std::vector<std::string> names;
  for (const auto& [name, text] : files) {
    WriteAtomically(dir / name, [&](std::ostream& out) {
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
    });
    names.push_back(name);
  }
  return names;
}

}  // namespace swarm::sim
