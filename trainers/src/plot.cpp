// PNG plots of a run folder (docs/design.md#interfaces), drawn with OpenCV's imgproc (no plotting library):
// latent-space scatter panels coloured by class, and metric curves against epochs / steps.
#include "m2as/trainers/plot.h"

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
#include "m2as/trainers/report.h"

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

std::string tick_label(double v) {
  if (std::fabs(v) < 1e-12) v = 0.0;  // no "-0" or "1.2e-17" at the origin
  return fmt::sprintf("%.4g", v);
}

// Hershey fonts are ASCII only: one '?' per non-ASCII UTF-8 character.
std::string ascii(const std::string& s) {
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x80)
      out += static_cast<char>(c);
    else if ((c & 0xC0) != 0x80)
      out += '?';
  }
  return out;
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
void plot_scatter_panels(const std::vector<ScatterPanel>& panels, const std::string& path, int panel_size) {
  if (panel_size < 120 || panel_size > 4000)
    throw Error(fmt::format("{}: scatter panel size: expected 120..4000 pixels, got {}", path, panel_size));
  std::vector<PanelData> data;
  for (const auto& p : panels) data.push_back(panel_data(p, path));
  if (data.empty()) data.push_back(PanelData{"(no panels)", {}, {}});

  Range rx, ry;
  std::set<int64_t> classes;
  for (const auto& d : data) {
    for (size_t i = 0; i < d.labels.size(); ++i) {
      const float x = d.xy[2 * i], y = d.xy[2 * i + 1];
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      rx.add(x);
      ry.add(y);
      classes.insert(d.labels[i]);
    }
  }
  rx = rx.finished(0.05);
  ry = ry.finished(0.05);

  const int n = static_cast<int>(data.size());
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const int rows = (n + cols - 1) / cols;
  const int S = panel_size;
  const int width = cols * S;

  // Legend layout first (it sets the image height): "classes" then wrapped items.
  constexpr size_t kMaxLegend = 60;
  const double legend_scale = 0.45;
  std::vector<std::pair<int64_t, cv::Point>> items;
  int legend_h = 0;
  if (!classes.empty()) {
    int x = 12 + text_width("classes", legend_scale) + 14, row = 0;
    for (int64_t c : classes) {
      if (items.size() == kMaxLegend) break;
      const int w = 16 + text_width(std::to_string(c), legend_scale) + 14;
      if (x + w > width - 8 && x > 100) {
        ++row;
        x = 12 + text_width("classes", legend_scale) + 14;
      }
      items.emplace_back(c, cv::Point(x, 16 + 22 * row));
      x += w;
    }
    legend_h = 32 + 22 * row;
  }

  cv::Mat img(rows * S + legend_h, width, CV_8UC3, kWhite);
  const int radius = std::max(2, S / 150);
  const int L = 56, R = 14, T = 30, B = 26;
  for (int k = 0; k < n; ++k) {
    const PanelData& d = data[static_cast<size_t>(k)];
    const int ox = (k % cols) * S, oy = (k / cols) * S;
    const int x0 = ox + L, x1 = ox + S - R, y0 = oy + T, y1 = oy + S - B;
    draw_text(img, d.title, ox + S / 2, oy + T / 2, 0.55, kBlack, S - 12, Align::kCenter);
    cv::rectangle(img, cv::Point(x0, y0), cv::Point(x1, y1), kBlack, 1);
    for (int t : {x0, x1}) cv::line(img, cv::Point(t, y1), cv::Point(t, y1 + 4), kBlack, 1);
    for (int t : {y0, y1}) cv::line(img, cv::Point(x0 - 4, t), cv::Point(x0, t), kBlack, 1);
    draw_text(img, tick_label(rx.lo), x0, y1 + 14, 0.4, kDark, (x1 - x0) / 2 - 4);
    draw_text(img, tick_label(rx.hi), x1, y1 + 14, 0.4, kDark, (x1 - x0) / 2 - 4, Align::kRight);
    draw_text(img, tick_label(ry.lo), x0 - 6, y1, 0.4, kDark, L - 10, Align::kRight);
    draw_text(img, tick_label(ry.hi), x0 - 6, y0, 0.4, kDark, L - 10, Align::kRight);
    if (d.labels.empty())
      draw_text(img, "no points", (x0 + x1) / 2, (y0 + y1) / 2, 0.45, kDark, x1 - x0, Align::kCenter);
    for (size_t i = 0; i < d.labels.size(); ++i) {
      const float x = d.xy[2 * i], y = d.xy[2 * i + 1];
      if (!std::isfinite(x) || !std::isfinite(y)) continue;
      const int px = x0 + static_cast<int>(std::lround(rx.frac(x) * (x1 - x0)));
      const int py = y1 - static_cast<int>(std::lround(ry.frac(y) * (y1 - y0)));
      cv::circle(img, cv::Point(px, py), radius, bgr(d.labels[i]), cv::FILLED, cv::LINE_AA);
    }
  }

  if (legend_h > 0) {
    const int top = rows * S;
    cv::line(img, cv::Point(8, top + 2), cv::Point(width - 8, top + 2), kGrid, 1);
    draw_text(img, "classes", 12, top + 16, legend_scale, kBlack, width - 24);
    for (const auto& [c, p] : items) {
      cv::circle(img, cv::Point(p.x + 5, top + p.y), 5, bgr(c), cv::FILLED, cv::LINE_AA);
      draw_text(img, std::to_string(c), p.x + 16, top + p.y, legend_scale, kBlack, width);
    }
    if (classes.size() > items.size()) {
      const auto& last = items.back().second;
      draw_text(img, fmt::format("... ({} classes)", classes.size()), last.x + 60, top + last.y, legend_scale, kDark,
                width);
    }
  }
  write_image(img, path);
}

// ---------------------------------------------------------------------------------------------
void plot_lines(const std::vector<Series>& series, const std::string& title, const std::string& xlabel,
                const std::string& path, int width, int height) {
  if (width < 240 || height < 160 || width > 8000 || height > 8000)
    throw Error(
        fmt::format("{}: line plot size: expected 240..8000 x 160..8000 pixels, got "
                    "{}x{}",
                    path, width, height));
  Range rx, ry;
  for (const auto& s : series) {
    if (s.x.size() != s.y.size())
      throw Error(fmt::format("{}: series '{}': expected as many x as y values, got {} x and {} y", path, s.name,
                              s.x.size(), s.y.size()));
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      rx.add(s.x[i]);
      ry.add(s.y[i]);
    }
  }
  const bool any_data = rx.lo <= rx.hi;
  rx = rx.finished(0.0);
  ry = ry.finished(0.05);

  constexpr int kTicks = 5;
  const double tick_scale = 0.42, legend_scale = 0.45;
  std::vector<std::string> ylabels;
  int ylabel_w = 0;
  for (int i = 0; i < kTicks; ++i) {
    ylabels.push_back(tick_label(ry.lo + (ry.hi - ry.lo) * i / (kTicks - 1)));
    ylabel_w = std::max(ylabel_w, text_width(ylabels.back(), tick_scale));
  }
  int legend_w = 0;
  for (const auto& s : series) legend_w = std::max(legend_w, text_width(ascii(s.name), legend_scale));
  if (!series.empty()) legend_w = std::min(legend_w + 44, width / 3);

  const int x0 = std::min(ylabel_w + 18, width / 4), x1 = width - 16 - legend_w;
  const int y0 = 42, y1 = height - 48;
  cv::Mat img(height, width, CV_8UC3, kWhite);
  draw_text(img, title, width / 2, 20, 0.6, kBlack, width - 20, Align::kCenter);

  for (int i = 0; i < kTicks; ++i) {
    const double f = static_cast<double>(i) / (kTicks - 1);
    const int px = x0 + static_cast<int>(std::lround(f * (x1 - x0)));
    const int py = y1 - static_cast<int>(std::lround(f * (y1 - y0)));
    cv::line(img, cv::Point(px, y0), cv::Point(px, y1), kGrid, 1);
    cv::line(img, cv::Point(x0, py), cv::Point(x1, py), kGrid, 1);
    cv::line(img, cv::Point(px, y1), cv::Point(px, y1 + 5), kBlack, 1);
    cv::line(img, cv::Point(x0 - 5, py), cv::Point(x0, py), kBlack, 1);
    const Align xa = i == 0 ? Align::kLeft : (i == kTicks - 1 ? Align::kRight : Align::kCenter);
    const int xpos = i == 0 ? px - 4 : (i == kTicks - 1 ? px + 4 : px);
    draw_text(img, tick_label(rx.lo + (rx.hi - rx.lo) * f), xpos, y1 + 15, tick_scale, kDark,
              (x1 - x0) / (kTicks - 1) - 6, xa);
    draw_text(img, ylabels[static_cast<size_t>(i)], x0 - 8, py, tick_scale, kDark, x0 - 10, Align::kRight);
  }
  cv::rectangle(img, cv::Point(x0, y0), cv::Point(x1, y1), kBlack, 1);
  draw_text(img, xlabel, (x0 + x1) / 2, height - 14, 0.5, kBlack, x1 - x0, Align::kCenter);
  if (!any_data) draw_text(img, "no data", (x0 + x1) / 2, (y0 + y1) / 2, 0.5, kDark, x1 - x0, Align::kCenter);

  auto to_pixel = [&](double x, double y) {
    return cv::Point(x0 + static_cast<int>(std::lround(rx.frac(x) * (x1 - x0))),
                     y1 - static_cast<int>(std::lround(ry.frac(y) * (y1 - y0))));
  };
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const cv::Scalar colour = bgr(static_cast<int64_t>(k));
    std::vector<cv::Point> pts;
    for (size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) pts.push_back(to_pixel(s.x[i], s.y[i]));
    if (pts.size() > 1) cv::polylines(img, pts, false, colour, 2, cv::LINE_AA);
    if (pts.size() <= 40)
      for (const auto& p : pts) cv::circle(img, p, 3, colour, cv::FILLED, cv::LINE_AA);
  }

  if (!series.empty()) {
    const int lx = x1 + 12;
    for (size_t k = 0; k < series.size(); ++k) {
      const int ly = y0 + 10 + 20 * static_cast<int>(k);
      if (ly > y1) break;
      const cv::Scalar colour = bgr(static_cast<int64_t>(k));
      cv::line(img, cv::Point(lx, ly), cv::Point(lx + 22, ly), colour, 2, cv::LINE_AA);
      draw_text(img, series[k].name, lx + 28, ly, legend_scale, kBlack, width - lx - 32);
    }
  }
  write_image(img, path);
}

}  // namespace m2as::trainers
