// PNG plots of a run folder (docs/design.md#interfaces), drawn with OpenCV's imgproc (no plotting library):
// latent-space scatter panels coloured by class, and metric curves against epochs / steps.
#include "m2as/trainers/plot/plot.h"

#include <fmt/format.h>
#include <fmt/printf.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "m2as/core/error.h"
#include "m2as/core/image.h"

namespace m2as::trainers {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255), kGrid(225, 225, 225), kDark(60, 60, 60);

// Matplotlib's tab10, then navy and black.
constexpr std::array<std::array<uint8_t, 3>, 12> kPalette = {{{31, 119, 180},
                                                              {255, 127, 14},
                                                              {44, 160, 44},
                                                              {214, 39, 40},
                                                              {148, 103, 189},
                                                              {140, 86, 75},
                                                              {227, 119, 194},
                                                              {127, 127, 127},
                                                              {188, 189, 34},
                                                              {23, 190, 207},
                                                              {0, 0, 128},
                                                              {0, 0, 0}}};

cv::Scalar bgr(int64_t label) {
  const auto c = class_colour(label);
  return cv::Scalar(c[2], c[1], c[0]);
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // A usable, non-degenerate range: [0, 1] without data, widened around a constant.
  Range finished(double margin) const {
    Range r = *this;
    if (!(r.lo <= r.hi)) return Range{0.0, 1.0};
    if (r.hi - r.lo <= 1e-12 * std::max(1.0, std::fabs(r.lo))) {
      const double d = std::max(0.5, 0.05 * std::fabs(r.lo));
      return Range{r.lo - d, r.hi + d};
    }
    const double d = margin * (r.hi - r.lo);
    return Range{r.lo - d, r.hi + d};
  }
  double frac(double v) const { return (v - lo) / (hi - lo); }
};

std::string ascii(const std::string& s) { return plot_text(s); }

// The round-number ticks inside [r.lo, r.hi] and their spacing.
struct Ticks {
  std::vector<double> at;
  double step = 1.0;
};
Ticks ticks_inside(const Range& r, int target = 5) {
  const auto all = nice_ticks(r.lo, r.hi, target);
  Ticks t;
  t.step = all.size() > 1 ? all[1] - all[0] : 1.0;
  for (double v : all)
    if (v >= r.lo - 1e-9 * t.step && v <= r.hi + 1e-9 * t.step) t.at.push_back(v);
  return t;
}

int text_width(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

enum class Align { kLeft, kCenter, kRight };

// Draws `text` with its vertical middle at `y`, shrinking (down to 0.3) and then shortening it
// to fit in `max_width` pixels. Returns the width drawn.
int draw_text(cv::Mat& img, const std::string& raw, int x, int y, double scale, cv::Scalar colour, int max_width,
              Align align = Align::kLeft) {
  std::string text = ascii(raw);
  if (text.empty() || max_width <= 0) return 0;
  while (scale > 0.3 && text_width(text, scale) > max_width) scale -= 0.05;
  if (text_width(text, scale) > max_width) {
    while (text.size() > 1 && text_width(text + "..", scale) > max_width) text.pop_back();
    text += "..";
  }
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  int left = x;
  if (align == Align::kCenter) left = x - size.width / 2;
  if (align == Align::kRight) left = x - size.width;
  cv::putText(img, text, cv::Point(left, y + size.height / 2), kFont, scale, colour, 1, cv::LINE_AA);
  return size.width;
}

struct PanelData {
  std::string title;
  std::vector<float> xy;  // x0, y0, x1, y1, ...
  std::vector<int64_t> labels;
};

PanelData panel_data(const ScatterPanel& p, const std::string& path) {
  PanelData d;
  d.title = p.title;
  if (!p.points.defined() || p.points.numel() == 0) return d;
  if (p.points.dim() != 2 || p.points.size(1) != 2)
    throw Error(fmt::format("{}: scatter panel '{}': expected points of shape [N, 2], got [{}]", path, p.title,
                            fmt::join(p.points.sizes().vec(), ", ")));
  const int64_t n = p.points.size(0);
  if (p.labels.defined() && (p.labels.dim() != 1 || p.labels.size(0) != n))
    throw Error(fmt::format("{}: scatter panel '{}': expected labels of shape [{}], got [{}]", path, p.title, n,
                            fmt::join(p.labels.sizes().vec(), ", ")));
  auto pts = p.points.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  d.xy.assign(pts.data_ptr<float>(), pts.data_ptr<float>() + 2 * n);
  if (p.labels.defined()) {
    auto lab = p.labels.detach().to(torch::kCPU, torch::kInt64).contiguous();
    d.labels.assign(lab.data_ptr<int64_t>(), lab.data_ptr<int64_t>() + n);
  } else {
    d.labels.assign(static_cast<size_t>(n), 0);
  }
  return d;
}

}  // namespace

std::array<uint8_t, 3> class_colour(int64_t label) {
  const auto n = static_cast<int64_t>(kPalette.size());
  return kPalette[static_cast<size_t>(((label % n) + n) % n)];
}

// ---------------------------------------------------------------------------------------------
// A y-axis label, turned a quarter left: drawn on its own image, turned and copied in with its
// left edge at x and centred on y (at most `room` pixels long).
static void draw_vertical_text(cv::Mat& img, const std::string& utf8, int x, int y, int room) {
  const std::string text = ascii(utf8);
  const int tw = std::max(8, std::min(text_width(text, 0.45) + 4, room)), th = 18;
  cv::Mat label(th, tw, CV_8UC3, kWhite);
  draw_text(label, utf8, tw / 2, th / 2, 0.45, kBlack, tw - 2, Align::kCenter);
  cv::Mat turned;
  cv::rotate(label, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int ly = y - turned.rows / 2;
  if (x >= 0 && x + turned.cols <= img.cols && ly >= 0 && ly + turned.rows <= img.rows)
    turned.copyTo(img(cv::Rect(x, ly, turned.cols, turned.rows)));
}

namespace {

constexpr double kScatterLegendScale = 0.45;

// The class legend under the panels: "classes", then each class's dot and number, wrapped into
// rows of `width`; its height.
struct ScatterLegend {
  std::vector<std::pair<int64_t, cv::Point>> items;
  size_t classes = 0;
  int height = 0;
};
ScatterLegend scatter_legend(const std::set<int64_t>& classes, int width) {
  constexpr size_t kMaxLegend = 60;
  ScatterLegend legend;
  legend.classes = classes.size();
  if (classes.empty()) return legend;
  const int start = 12 + text_width("classes", kScatterLegendScale) + 14;
  int x = start, row = 0;
  for (int64_t c : classes) {
    if (legend.items.size() == kMaxLegend) break;
    const int w = 16 + text_width(std::to_string(c), kScatterLegendScale) + 14;
    if (x + w > width - 8 && x > 100) ++row, x = start;
    legend.items.emplace_back(c, cv::Point(x, 16 + 22 * row));
    x += w;
  }
  legend.height = 32 + 22 * row;
  return legend;
}

void draw_scatter_legend(cv::Mat& img, const ScatterLegend& legend, int top, int width) {
  if (legend.height == 0) return;
  cv::line(img, cv::Point(8, top + 2), cv::Point(width - 8, top + 2), kGrid, 1);
  draw_text(img, "classes", 12, top + 16, kScatterLegendScale, kBlack, width - 24);
  for (const auto& [c, p] : legend.items) {
    cv::circle(img, cv::Point(p.x + 5, top + p.y), 5, bgr(c), cv::FILLED, cv::LINE_AA);
    draw_text(img, std::to_string(c), p.x + 16, top + p.y, kScatterLegendScale, kBlack, width);
  }
  if (legend.classes > legend.items.size()) {
    const auto& last = legend.items.back().second;
    draw_text(img, fmt::format("... ({} classes)", legend.classes), last.x + 60, top + last.y, kScatterLegendScale,
              kDark, width);
  }
}

// The shared axes of every scatter panel: ranges and ticks.
struct ScatterAxes {
  Range rx, ry;
  Ticks xt, yt;
};

// One scatter panel of size S at (ox, oy), with margins (L, R, T, B) around its frame.
void draw_scatter_panel(cv::Mat& img, const PanelData& d, const ScatterAxes& a, int ox, int oy, int S, int L, int R,
                        int T, int B) {
  const int x0 = ox + L, x1 = ox + S - R, y0 = oy + T, y1 = oy + S - B;
  draw_text(img, d.title, ox + S / 2, oy + T / 2, 0.55, kBlack, S - 12, Align::kCenter);
  cv::rectangle(img, cv::Point(x0, y0), cv::Point(x1, y1), kBlack, 1);
  const int room = (x1 - x0) / std::max<int>(1, static_cast<int>(a.xt.at.size()) - 1) - 4;
  for (double t : a.xt.at) {
    const int px = x0 + static_cast<int>(std::lround(a.rx.frac(t) * (x1 - x0)));
    cv::line(img, cv::Point(px, y1), cv::Point(px, y1 + 4), kBlack, 1);
    draw_text(img, tick_text(t, a.xt.step), px, y1 + 14, 0.4, kDark, room, Align::kCenter);
  }
  for (double t : a.yt.at) {
    const int py = y1 - static_cast<int>(std::lround(a.ry.frac(t) * (y1 - y0)));
    cv::line(img, cv::Point(x0 - 4, py), cv::Point(x0, py), kBlack, 1);
    draw_text(img, tick_text(t, a.yt.step), x0 - 6, py, 0.4, kDark, L - 10, Align::kRight);
  }
  if (d.labels.empty()) draw_text(img, "no points", (x0 + x1) / 2, (y0 + y1) / 2, 0.45, kDark, x1 - x0, Align::kCenter);
  const int radius = std::max(2, S / 150);
  for (size_t i = 0; i < d.labels.size(); ++i) {
    const float x = d.xy[2 * i], y = d.xy[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y)) continue;
    const int px = x0 + static_cast<int>(std::lround(a.rx.frac(x) * (x1 - x0)));
    const int py = y1 - static_cast<int>(std::lround(a.ry.frac(y) * (y1 - y0)));
    cv::circle(img, cv::Point(px, py), radius, bgr(d.labels[i]), cv::FILLED, cv::LINE_AA);
  }
}

}  // namespace

void plot_scatter_panels(const std::vector<ScatterPanel>& panels, const std::string& path, int panel_size) {
  if (panel_size < 120 || panel_size > 4000)
    throw Error(fmt::format("{}: scatter panel size: expected 120..4000 pixels, got {}", path, panel_size));
  std::vector<PanelData> data;
  for (const auto& p : panels) data.push_back(panel_data(p, path));
  if (data.empty()) data.push_back(PanelData{"(no panels)", {}, {}});
  ScatterAxes axes;
  std::set<int64_t> classes;
  for (const auto& d : data)
    for (size_t i = 0; i < d.labels.size(); ++i) {
      const float x = d.xy[2 * i], y = d.xy[2 * i + 1];
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      axes.rx.add(x);
      axes.ry.add(y);
      classes.insert(d.labels[i]);
    }
  axes.rx = axes.rx.finished(0.05);
  axes.ry = axes.ry.finished(0.05);
  // Ticks on round numbers; the axes end on the outermost ones.
  axes.xt = ticks_inside(axes.rx), axes.yt = ticks_inside(axes.ry);
  const int n = static_cast<int>(data.size());
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const int rows = (n + cols - 1) / cols, S = panel_size, width = cols * S;
  const ScatterLegend legend = scatter_legend(classes, width);  // it sets the image height
  cv::Mat img(rows * S + legend.height, width, CV_8UC3, kWhite);
  bool axis_names = false;
  for (const auto& p : panels) axis_names = axis_names || !p.xlabel.empty() || !p.ylabel.empty();
  const int L = axis_names ? 74 : 56, R = 14, T = 30, B = axis_names ? 44 : 26;
  for (int k = 0; k < n; ++k) {
    const int ox = (k % cols) * S, oy = (k / cols) * S;
    if (k < static_cast<int>(panels.size())) {
      const auto& p = panels[static_cast<size_t>(k)];
      if (!p.xlabel.empty())
        draw_text(img, p.xlabel, ox + (L + S - R) / 2, oy + S - 12, 0.45, kBlack, S - L - R, Align::kCenter);
      if (!p.ylabel.empty()) draw_vertical_text(img, p.ylabel, ox + 4, oy + (T + S - B) / 2, S - T - B);
    }
    draw_scatter_panel(img, data[static_cast<size_t>(k)], axes, ox, oy, S, L, R, T, B);
  }
  draw_scatter_legend(img, legend, rows * S, width);
  write_image(img, path);
}

// ---------------------------------------------------------------------------------------------
std::string plot_text(const std::string& utf8) {
  static const std::vector<std::pair<std::string, std::string>> kSymbols{
      {"²", "2"},     {"³", "3"},    {"±", "+/-"},   {"μ", "mu"},  {"σ", "sigma"}, {"λ", "lambda"},
      {"α", "alpha"}, {"β", "beta"}, {"γ", "gamma"}, {"ε", "eps"}, {"→", "->"},    {"←", "<-"},
      {"·", "*"},     {"×", "x"},    {"−", "-"},     {"–", "-"},   {"—", "-"},     {"≥", ">="},
      {"≤", "<="},    {"≈", "~"},    {"‖", "||"},    {"Σ", "sum"}, {"°", " deg"}};
  std::string out;
  for (size_t i = 0; i < utf8.size();) {
    const auto c = static_cast<unsigned char>(utf8[i]);
    if (c < 0x80) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    size_t len = (c & 0xE0) == 0xC0 ? 2 : (c & 0xF0) == 0xE0 ? 3 : (c & 0xF8) == 0xF0 ? 4 : 1;
    len = std::min(len, utf8.size() - i);
    const std::string ch = utf8.substr(i, len);
    auto it = std::find_if(kSymbols.begin(), kSymbols.end(), [&](const auto& p) { return p.first == ch; });
    out += it != kSymbols.end() ? it->second : "?";
    i += len;
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(std::isfinite(lo) && std::isfinite(hi))) return {0.0, 1.0};
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo <= 1e-12 * std::max(1.0, std::fabs(lo))) {
    const double d = std::max(0.5, 0.05 * std::fabs(lo));
    lo -= d, hi += d;
  }
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * mag;
  for (double m : {1.0, 2.0, 5.0})
    if (m * mag >= raw * (1 - 1e-9)) {
      step = m * mag;
      break;
    }
  const double first = std::floor(lo / step + 1e-9) * step, last = std::ceil(hi / step - 1e-9) * step;
  std::vector<double> ticks;
  for (int k = 0; first + k * step <= last + step * 1e-6 && k < 1000; ++k) ticks.push_back(first + k * step);
  return ticks;
}

std::string tick_text(double v, double step) {
  if (std::fabs(v) < step * 1e-6) v = 0.0;
  const double a = std::max(std::fabs(v), step);
  std::string suffix;
  if (a >= 1e6 && step >= 1e5) {
    v /= 1e6, step /= 1e6, suffix = "M";
  } else if (a >= 1e4 && step >= 1e3) {
    v /= 1e3, step /= 1e3, suffix = "k";
  }
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  return fmt::format("{:.{}f}{}", v, decimals, suffix);
}

namespace {

struct PanelFrame {
  int x0, x1, y0, y1;
  Range rx, ry;
  cv::Point to_pixel(double x, double y) const {
    return cv::Point(x0 + static_cast<int>(std::lround(rx.frac(x) * (x1 - x0))),
                     y1 - static_cast<int>(std::lround(ry.frac(y) * (y1 - y0))));
  }
};

// A panel's y values kept inside its fixed range (a share's mean ± sd stays in [0, 1]).
struct YClamp {
  double lo, hi;
  double operator()(double v) const {
    if (std::isfinite(lo)) v = std::max(v, lo);
    if (std::isfinite(hi)) v = std::min(v, hi);
    return v;
  }
};

// The y range of a panel's points and bands, widened to its fixed range; `any_data` says whether
// it holds a point at all.
Range panel_y_range(const LinePanel& p, const YClamp& clamp, bool& any_data) {
  Range ry;
  for (const auto& s : p.series)
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const double sd = i < s.sd.size() && std::isfinite(s.sd[i]) ? s.sd[i] : 0.0;
      ry.add(clamp(s.y[i] - sd));
      ry.add(clamp(s.y[i] + sd));
    }
  any_data = ry.lo <= ry.hi;
  if (std::isfinite(p.y_min)) ry.lo = any_data ? std::min(ry.lo, p.y_min) : p.y_min;
  if (std::isfinite(p.y_max)) ry.hi = any_data ? std::max(ry.hi, p.y_max) : p.y_max;
  ry = ry.finished(0.05);
  ry.lo = clamp(ry.lo), ry.hi = clamp(ry.hi);
  return ry;
}

constexpr double kTickScale = 0.42, kLegendScale = 0.42;

// The legend sits in rows above the frame, entries side by side, as many rows as the names need.
struct LegendEntry {
  std::string name;
  int x, row;
};
std::vector<LegendEntry> legend_entries(const LinePanel& p, int x0, int x1, int& rows) {
  std::vector<LegendEntry> legend;
  rows = 0;
  if (p.point_labels) return legend;
  int lx = x0;
  for (const auto& s : p.series) {
    const std::string name = s.name + (s.sd.empty() ? "" : " (band: " + s.band + ")");
    const int need = 28 + text_width(ascii(name), kLegendScale) + 16;
    if (lx + need > x1 && lx > x0) lx = x0, ++rows;
    legend.push_back({name, lx, rows});
    lx += need;
  }
  if (!legend.empty()) ++rows;
  return legend;
}

// The frame's grid, ticks with their labels, and the axis names.
void draw_axes(cv::Mat& img, const PanelFrame& f, const Ticks& xt, const Ticks& yt,
               const std::vector<std::string>& ylabels, int ox) {
  for (size_t i = 0; i < xt.at.size(); ++i) {
    const int px = f.to_pixel(xt.at[i], f.ry.lo).x;
    cv::line(img, cv::Point(px, f.y0), cv::Point(px, f.y1), kGrid, 1);
    cv::line(img, cv::Point(px, f.y1), cv::Point(px, f.y1 + 4), kBlack, 1);
    const int room = (f.x1 - f.x0) / std::max<int>(1, static_cast<int>(xt.at.size()) - 1) - 4;
    draw_text(img, tick_text(xt.at[i], xt.step), px, f.y1 + 14, kTickScale, kDark, room, Align::kCenter);
  }
  for (size_t i = 0; i < yt.at.size(); ++i) {
    const int py = f.to_pixel(f.rx.lo, yt.at[i]).y;
    cv::line(img, cv::Point(f.x0, py), cv::Point(f.x1, py), kGrid, 1);
    cv::line(img, cv::Point(f.x0 - 4, py), cv::Point(f.x0, py), kBlack, 1);
    draw_text(img, ylabels[i], f.x0 - 7, py, kTickScale, kDark, f.x0 - ox - 22, Align::kRight);
  }
  cv::rectangle(img, cv::Point(f.x0, f.y0), cv::Point(f.x1, f.y1), kBlack, 1);
}

// Every series: its ±sd band (light, under the line), its line, and its points when few.
void draw_series(cv::Mat& img, const LinePanel& p, const PanelFrame& f, const YClamp& clamp) {
  for (size_t k = 0; k < p.series.size(); ++k) {
    const Series& s = p.series[k];
    const cv::Scalar colour = bgr(static_cast<int64_t>(k));
    std::vector<cv::Point> pts, upper, lower;
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      pts.push_back(f.to_pixel(s.x[i], s.y[i]));
      if (i < s.sd.size() && std::isfinite(s.sd[i])) {
        upper.push_back(f.to_pixel(s.x[i], clamp(s.y[i] + s.sd[i])));
        lower.push_back(f.to_pixel(s.x[i], clamp(s.y[i] - s.sd[i])));
      }
    }
    if (upper.size() > 1) {
      std::vector<cv::Point> band(upper);
      band.insert(band.end(), lower.rbegin(), lower.rend());
      cv::Mat overlay = img.clone();
      cv::fillPoly(overlay, std::vector<std::vector<cv::Point>>{band}, colour, cv::LINE_AA);
      cv::addWeighted(overlay, 0.2, img, 0.8, 0.0, img);
    }
    if (pts.size() > 1) cv::polylines(img, pts, false, colour, 2, cv::LINE_AA);
    if (pts.size() <= 40)
      for (const auto& q : pts) cv::circle(img, q, 3, colour, cv::FILLED, cv::LINE_AA);
  }
}

// Each series named beside its last point (left of it near the right edge), moved down a line at
// a time past the names already placed.
void draw_point_labels(cv::Mat& img, const LinePanel& p, const PanelFrame& f) {
  std::vector<cv::Rect> placed;
  for (const auto& s : p.series)
    for (size_t i = s.x.size(); i-- > 0;) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const cv::Point q = f.to_pixel(s.x[i], s.y[i]);
      const int tw = text_width(ascii(s.name), kLegendScale), th = 14;
      const bool left = q.x + 6 + tw > f.x1;
      cv::Rect box(left ? q.x - 6 - tw : q.x + 6, q.y - 7 - th / 2, tw, th);
      for (int tries = 0; tries < 12; ++tries) {
        const bool clash =
            std::any_of(placed.begin(), placed.end(), [&](const cv::Rect& r) { return (r & box).area() > 0; });
        if (!clash) break;
        box.y += th;
      }
      placed.push_back(box);
      draw_text(img, s.name, left ? box.x + tw : box.x, box.y + th / 2, kLegendScale, kDark, f.x1 - f.x0,
                left ? Align::kRight : Align::kLeft);
      break;
    }
}

// Draws one panel into `img` in the rectangle (ox, oy, w, h) with the x range `rx` shared by all.
void draw_panel(cv::Mat& img, const LinePanel& p, const std::string& xlabel, const Range& rx, int ox, int oy, int w,
                int h) {
  const YClamp clamp{p.y_min, p.y_max};
  bool any_data = false;
  const Range ry = panel_y_range(p, clamp, any_data);
  const Ticks xt = ticks_inside(rx), yt = ticks_inside(ry);
  std::vector<std::string> ylabels;
  int ylabel_w = 0;
  for (double t : yt.at) {
    ylabels.push_back(tick_text(t, yt.step));
    ylabel_w = std::max(ylabel_w, text_width(ylabels.back(), kTickScale));
  }
  PanelFrame f;
  f.x0 = ox + std::min(ylabel_w + 34, w / 3);
  f.x1 = ox + w - 14;
  int legend_rows = 0;
  const auto legend = legend_entries(p, f.x0, f.x1, legend_rows);
  f.y0 = oy + 30 + 18 * legend_rows + (legend_rows > 0 ? 2 : 0);
  f.y1 = oy + h - 44;
  f.rx = rx;
  f.ry = ry;
  draw_text(img, p.title, ox + w / 2, oy + 14, 0.5, kBlack, w - 10, Align::kCenter);
  draw_axes(img, f, xt, yt, ylabels, ox);
  draw_text(img, xlabel, (f.x0 + f.x1) / 2, oy + h - 14, 0.45, kBlack, f.x1 - f.x0, Align::kCenter);
  if (!p.ylabel.empty()) draw_vertical_text(img, p.ylabel, ox + 2, (f.y0 + f.y1) / 2, f.y1 - f.y0);
  if (!any_data)
    draw_text(img, "no data", (f.x0 + f.x1) / 2, (f.y0 + f.y1) / 2, 0.5, kDark, f.x1 - f.x0, Align::kCenter);
  draw_series(img, p, f, clamp);
  for (size_t k = 0; k < legend.size(); ++k) {
    const int ly = oy + 36 + 18 * legend[k].row;
    const cv::Scalar colour = bgr(static_cast<int64_t>(k));
    cv::line(img, cv::Point(legend[k].x, ly), cv::Point(legend[k].x + 22, ly), colour, 2, cv::LINE_AA);
    draw_text(img, legend[k].name, legend[k].x + 28, ly, kLegendScale, kBlack, f.x1 - legend[k].x - 28);
  }
  if (p.point_labels) draw_point_labels(img, p, f);
}

void check_series(const std::vector<LinePanel>& panels, const std::string& path) {
  for (const auto& p : panels)
    for (const auto& s : p.series) {
      if (s.x.size() != s.y.size())
        throw Error(fmt::format("{}: series '{}': expected as many x as y values, got {} x and {} y", path, s.name,
                                s.x.size(), s.y.size()));
      if (!s.sd.empty() && s.sd.size() != s.y.size())
        throw Error(fmt::format("{}: series '{}': expected one sd per y value, got {} sd and {} y", path, s.name,
                                s.sd.size(), s.y.size()));
    }
}

}  // namespace

void plot_line_panels(const std::vector<LinePanel>& panels, const std::string& title, const std::string& xlabel,
                      const std::string& path, int panel_width, int panel_height, int columns) {
  if (panel_width < 240 || panel_height < 160 || panel_width > 8000 || panel_height > 8000 || columns < 1)
    throw Error(fmt::format("{}: plot size: expected panels of 240..8000 x 160..8000 pixels, got {}x{}", path,
                            panel_width, panel_height));
  check_series(panels, path);
  Range rx;
  for (const auto& p : panels)
    for (const auto& s : p.series)
      for (size_t i = 0; i < s.x.size(); ++i)
        if (std::isfinite(s.y[i])) rx.add(s.x[i]);
  rx = rx.finished(0.0);
  const int n = std::max<int>(1, static_cast<int>(panels.size()));
  const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  const int head = title.empty() ? 0 : 30;
  cv::Mat img(head + rows * panel_height, cols * panel_width, CV_8UC3, kWhite);
  if (head > 0) draw_text(img, title, img.cols / 2, 16, 0.6, kBlack, img.cols - 20, Align::kCenter);
  const std::vector<LinePanel> none{LinePanel{}};
  const auto& list = panels.empty() ? none : panels;
  for (int k = 0; k < static_cast<int>(list.size()); ++k)
    draw_panel(img, list[k], xlabel, rx, (k % cols) * panel_width, head + (k / cols) * panel_height, panel_width,
               panel_height);
  write_image(img, path);
}

void plot_lines(const std::vector<Series>& series, const std::string& title, const std::string& xlabel,
                const std::string& path, int width, int height) {
  if (width < 240 || height < 160 || width > 8000 || height > 8000)
    throw Error(
        fmt::format("{}: line plot size: expected 240..8000 x 160..8000 pixels, got {}x{}", path, width, height));
  LinePanel panel;
  panel.series = series;
  plot_line_panels({panel}, title, xlabel, path, width, height - (title.empty() ? 0 : 30), 1);
}

}  // namespace m2as::trainers
