// A small SVG writer for the tools' pictures (dfp-plan --svg, dfp-bench --svg):
// plain SVG 1.1 that any browser opens, one element per call, every text
// and attribute value XML-escaped. Coordinates are in user units (pixels);
// a Frame maps metres or milliseconds onto them.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace dfp::svg {

// "a < b & \"c\"" -> "a &lt; b &amp; &quot;c&quot;" (also ' and >); control
// characters other than tab and newline, which XML 1.0 forbids, become '?'.
std::string escape(const std::string& text);

// Presentation attributes of one element; empty strings and negative widths
// are left out. Colours are any CSS colour ("#1f77b4", "none").
struct Style {
  Style(std::string stroke_ = "none", std::string fill_ = "none", double stroke_width_ = -1, double opacity_ = -1,
        std::string dash_ = "")
      : stroke(std::move(stroke_)), fill(std::move(fill_)), stroke_width(stroke_width_), opacity(opacity_),
        dash(std::move(dash_)) {}
  std::string stroke, fill;
  double stroke_width, opacity;
  std::string dash;  // stroke-dasharray, e.g. "4 2"
};

class Document {
 public:
  // A width x height canvas with a white background.
  Document(double width, double height);

  double width() const { return width_; }
  double height() const { return height_; }

  void rect(double x, double y, double w, double h, const Style& s);
  // A rectangle of w x l centred at (cx, cy), its length axis at `angle_deg`
  // (counter-clockwise on screen): an oriented box.
  void box(double cx, double cy, double length, double width, double angle_deg, const Style& s);
  void line(double x1, double y1, double x2, double y2, const Style& s);
  void polyline(const std::vector<std::pair<double, double>>& pts, const Style& s);
  void polygon(const std::vector<std::pair<double, double>>& pts, const Style& s);
  void circle(double cx, double cy, double r, const Style& s);
  // anchor: "start", "middle" or "end".
  void text(double x, double y, const std::string& text, double size = 12, const std::string& anchor = "start",
            const std::string& fill = "#222");
  // <title> of the document (shown as the tab name).
  void title(const std::string& t);
  // <g> ... </g> around what follows; `id` may be empty. With a clip
  // rectangle, what the group draws outside it is not shown.
  void begin_group(const std::string& id = "");
  void begin_clipped_group(const std::string& id, double x, double y, double w, double h);
  void end_group();

  // The complete document. Open groups are closed.
  std::string str() const;
  // Writes str() to `path`; throws dfp::Error naming the path on failure.
  void save(const std::string& path) const;

 private:
  double width_, height_;
  std::string title_;
  std::string body_;
  int open_groups_ = 0;
  int clips_ = 0;
};

// Linear map of a data rectangle [x0, x1] x [y0, y1] onto a pixel rectangle
// (left, top, width, height), y pointing up in data and down on screen.
struct Frame {
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  double left = 0, top = 0, width = 1, height = 1;
  double px(double x) const { return left + (x - x0) / (x1 - x0) * width; }
  double py(double y) const { return top + height - (y - y0) / (y1 - y0) * height; }
  // Pixels per data unit along x.
  double sx() const { return width / (x1 - x0); }
};

// About `n` round tick values covering [lo, hi] (1, 2, 5 times a power of ten).
std::vector<double> ticks(double lo, double hi, int n = 5);

// A palette of distinguishable colours (Tableau 10), cycled by index.
const char* colour(int i);

}  // namespace dfp::svg
