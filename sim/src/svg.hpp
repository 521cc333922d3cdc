// Private to sim/src: the SVG primitives of the plots (lines, text, polylines, legends) and
// their deterministic number formatting.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace swarm::sim::detail {

// --- Number formatting (locale independent, deterministic) ------------------------------

/// Fixed-point text with `decimals` digits; "-0.00" becomes "0.00".
std::string Fixed(double v, int decimals);

std::string Px(double v);

std::string XmlEscape(std::string_view s);

struct LegendEntry {
  std::string label;
  std::string color;
  bool dashed = false;
  bool area = false;  ///< a filled swatch (formation polygon) instead of a line
};

class Svg {
 public:
  Svg(double w, double h) {
    s_ += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Px(w) + "\" height=\"" + Px(h) + "\" viewBox=\"0 0 " +
          Px(w) + " " + Px(h) + "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n";
    s_ += "<rect x=\"0\" y=\"0\" width=\"" + Px(w) + "\" height=\"" + Px(h) + "\" fill=\"white\"/>\n";
  }
  void Line(double x1, double y1, double x2, double y2, std::string_view color, double width, bool dashed = false) {
    s_ += "<line x1=\"" + Px(x1) + "\" y1=\"" + Px(y1) + "\" x2=\"" + Px(x2) + "\" y2=\"" + Px(y2) + "\" stroke=\"" +
          std::string(color) + "\" stroke-width=\"" + Fixed(width, 2) + "\"" +
          (dashed ? " stroke-dasharray=\"6,4\"" : "") + "/>\n";
  }
  void Rect(double x, double y, double w, double h, std::string_view stroke, std::string_view fill) {
    s_ += "<rect x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" width=\"" + Px(w) + "\" height=\"" + Px(h) + "\" fill=\"" +
          std::string(fill) + "\" stroke=\"" + std::string(stroke) + "\"/>\n";
  }
  /// anchor: start | middle | end; rotate: degrees about (x, y).
  void Text(double x, double y, std::string_view text, std::string_view anchor = "start", int size = 12,
            double rotate = 0.0) {
    s_ += "<text x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" text-anchor=\"" + std::string(anchor) + "\"";
    if (size != 12) s_ += " font-size=\"" + std::to_string(size) + "\"";
    if (rotate != 0.0) {
      s_ += " transform=\"rotate(" + Fixed(rotate, 1) + " " + Px(x) + " " + Px(y) + ")\"";
    }
    s_ += ">" + XmlEscape(text) + "</text>\n";
  }
  /// One polyline per series, always (an empty one when no point is finite).
  void Polyline(const std::vector<std::pair<double, double>>& pts, std::string_view color, double width, bool dashed) {
    s_ += "<polyline fill=\"none\" stroke=\"" + std::string(color) + "\" stroke-width=\"" + Fixed(width, 2) +
          "\" stroke-linejoin=\"round\"";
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
  void Polygon(const std::vector<std::pair<double, double>>& pts, std::string_view stroke, std::string_view fill,
               double fill_opacity) {
    s_ += "<polygon fill=\"" + std::string(fill) + "\" fill-opacity=\"" + Fixed(fill_opacity, 2) + "\" stroke=\"" +
          std::string(stroke) + "\" stroke-width=\"0.8\" points=\"";
    bool first = true;
    for (const auto& [x, y] : pts) {
      if (!first) s_ += ' ';
      first = false;
      s_ += Px(x) + "," + Px(y);
    }
    s_ += "\"/>\n";
  }
  void Circle(double x, double y, double r, std::string_view fill) {
    s_ += "<circle cx=\"" + Px(x) + "\" cy=\"" + Px(y) + "\" r=\"" + Px(r) + "\" fill=\"" + std::string(fill) +
          "\" stroke=\"black\" stroke-width=\"0.5\"/>\n";
  }
  void Legend(double x, double y, const std::vector<LegendEntry>& entries) {
    double yy = y;
    for (const LegendEntry& e : entries) {
      if (e.area) {
        s_ += "<rect x=\"" + Px(x) + "\" y=\"" + Px(yy - 7.0) + "\" width=\"24.00\" height=\"10.00\" fill=\"" +
              e.color + "\" fill-opacity=\"0.25\" stroke=\"#444444\" stroke-width=\"0.8\"/>\n";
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

}  // namespace swarm::sim::detail
