#include "tools/common/svg.h"

#include <charconv>
#include <cmath>
#include <fstream>

#include <dfp/error.h>

namespace dfp::svg {

namespace {

// Locale-independent, at most one decimal (a tenth of a pixel), no trailing
// zeros: "12.5", "-3", "0.1".
std::string num(double v) {
  if (!std::isfinite(v)) v = 0;
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 1);
  std::string s(buf, r.ptr);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string attrs(const Style& s) {
  std::string a = " stroke=\"" + escape(s.stroke) + "\" fill=\"" + escape(s.fill) + "\"";
  if (s.stroke_width >= 0) a += " stroke-width=\"" + num(s.stroke_width) + "\"";
  if (s.opacity >= 0) a += " opacity=\"" + num(s.opacity) + "\"";
  if (!s.dash.empty()) a += " stroke-dasharray=\"" + escape(s.dash) + "\"";
  return a;
}

std::string points(const std::vector<std::pair<double, double>>& pts) {
  std::string p;
  for (const auto& [x, y] : pts) {
    if (!p.empty()) p += ' ';
    p += num(x) + "," + num(y);
  }
  return p;
}

}  // namespace

std::string escape(const std::string& text) {
  std::string o;
  o.reserve(text.size());
  for (char ch : text) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t' && ch != '\n')
          o += '?';
        else
          o += ch;
    }
  }
  return o;
}

Document::Document(double width, double height) : width_(width), height_(height) {
  rect(0, 0, width, height, Style{"none", "white"});
}

void Document::rect(double x, double y, double w, double h, const Style& s) {
  body_ += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) + "\" height=\"" + num(h) + "\"" +
           attrs(s) + "/>\n";
}

void Document::box(double cx, double cy, double length, double width, double angle_deg, const Style& s) {
  // Screen y points down, so a counter-clockwise angle is a negative rotation.
  body_ += "<rect x=\"" + num(-length / 2) + "\" y=\"" + num(-width / 2) + "\" width=\"" + num(length) +
           "\" height=\"" + num(width) + "\" transform=\"translate(" + num(cx) + " " + num(cy) + ") rotate(" +
           num(-angle_deg) + ")\"" + attrs(s) + "/>\n";
}

void Document::line(double x1, double y1, double x2, double y2, const Style& s) {
  body_ += "<line x1=\"" + num(x1) + "\" y1=\"" + num(y1) + "\" x2=\"" + num(x2) + "\" y2=\"" + num(y2) + "\"" +
           attrs(s) + "/>\n";
}

void Document::polyline(const std::vector<std::pair<double, double>>& pts, const Style& s) {
  body_ += "<polyline points=\"" + points(pts) + "\"" + attrs(s) + "/>\n";
}

void Document::polygon(const std::vector<std::pair<double, double>>& pts, const Style& s) {
  body_ += "<polygon points=\"" + points(pts) + "\"" + attrs(s) + "/>\n";
}

void Document::circle(double cx, double cy, double r, const Style& s) {
  body_ += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"" + num(r) + "\"" + attrs(s) + "/>\n";
}

void Document::text(double x, double y, const std::string& t, double size, const std::string& anchor,
                    const std::string& fill) {
  body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-size=\"" + num(size) + "\" text-anchor=\"" +
           escape(anchor) + "\" fill=\"" + escape(fill) + "\">" + escape(t) + "</text>\n";
}

void Document::title(const std::string& t) { title_ = t; }

void Document::begin_group(const std::string& id) {
  body_ += id.empty() ? std::string("<g>\n") : "<g id=\"" + escape(id) + "\">\n";
  ++open_groups_;
}

void Document::begin_clipped_group(const std::string& id, double x, double y, double w, double h) {
  const std::string clip = "clip" + std::to_string(++clips_);
  body_ += "<defs><clipPath id=\"" + clip + "\"><rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) +
           "\" height=\"" + num(h) + "\"/></clipPath></defs>\n";
  body_ += "<g" + (id.empty() ? std::string() : " id=\"" + escape(id) + "\"") + " clip-path=\"url(#" + clip + ")\">\n";
  ++open_groups_;
}

void Document::end_group() {
  if (open_groups_ == 0) return;
  body_ += "</g>\n";
  --open_groups_;
}

std::string Document::str() const {
  std::string s = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + num(width_) + "\" height=\"" +
       num(height_) + "\" viewBox=\"0 0 " + num(width_) + " " + num(height_) +
       "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\">\n";
  if (!title_.empty()) s += "<title>" + escape(title_) + "</title>\n";
  s += body_;
  for (int i = 0; i < open_groups_; ++i) s += "</g>\n";
  s += "</svg>\n";
  return s;
}

void Document::save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  f << str();
  if (!f) throw Error(path + ": cannot write the SVG file");
}

std::vector<double> ticks(double lo, double hi, int n) {
  std::vector<double> t;
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi) || n < 1) return t;
  const double raw = (hi - lo) / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) {
      step = m * mag;
      break;
    }
  for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) t.push_back(std::abs(v) < step * 1e-9 ? 0 : v);
  return t;
}

const char* colour(int i) {
  static const char* k[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                            "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return k[((i % 10) + 10) % 10];
}

}  // namespace dfp::svg
