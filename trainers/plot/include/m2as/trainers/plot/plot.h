// PNG plots of a run folder drawn with OpenCV (third_party_notes.md says why no plotting library):
// scatter panels for latent spaces, line plots and panels of metrics against epochs / steps.
#pragma once

#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace m2as::trainers {

/// One scatter panel: 2-D points [N, 2] coloured by integer class [N].
struct ScatterPanel {
  std::string title;
  torch::Tensor points;  // float [N, 2]
  torch::Tensor labels;  // int64 [N]
  /// Axis names (e.g. "z[0]", "z[1]"); none when empty.
  std::string xlabel = "", ylabel = "";
};

/// The colour {r, g, b} of class `label` (and of series number `label` in plot_lines): a fixed
/// palette of 12 distinct colours, cycled.
std::array<uint8_t, 3> class_colour(int64_t label);

/// Draws the panels in a grid (all panels share the axis range of the union of their points),
/// with a class colour legend, and writes a PNG. Throws m2as::Error if it cannot be written.
void plot_scatter_panels(const std::vector<ScatterPanel>& panels, const std::string& path, int panel_size = 360);

/// One curve: y against x; with `sd` (one value per point) a band y ± sd is drawn under it
/// (for a y that is a mean over episodes), and the legend names the band by `band`.
struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> sd = {};
  /// What the band's half width is, for the legend: "+/- sd", "95 % CI".
  std::string band = "+/- sd";
};

/// One panel of a line plot: one quantity, its unit in the y label, shared x axis with the others.
struct LinePanel {
  std::string title;
  /// The quantity and its unit, e.g. "path length (m)".
  std::string ylabel;
  std::vector<Series> series;
  /// A fixed y range (e.g. 0 and 1 for a share); NaN: from the data.
  double y_min = std::numeric_limits<double>::quiet_NaN(), y_max = std::numeric_limits<double>::quiet_NaN();
  /// Name each series beside its last point instead of in the legend (for scatters of a few
  /// points, e.g. an accuracy-path plane with more entries than the palette has colours).
  bool point_labels = false;
};

/// Line plot of several curves with axes, ticks on round numbers, labels and a legend (in as many
/// rows as the names need), written
/// as PNG. Non-finite values are skipped.
void plot_lines(const std::vector<Series>& series, const std::string& title, const std::string& xlabel,
                const std::string& path, int width = 800, int height = 500);

/// Panels side by side (at most `columns` per row), each with its own y axis, written as one PNG.
void plot_line_panels(const std::vector<LinePanel>& panels, const std::string& title, const std::string& xlabel,
                      const std::string& path, int panel_width = 480, int panel_height = 320, int columns = 2);

/// Tick positions on round numbers (1, 2 or 5 × 10^n apart) that cover [lo, hi] with about
/// `target` ticks; the first is <= lo and the last >= hi.
std::vector<double> nice_ticks(double lo, double hi, int target = 5);

/// A tick's label for ticks `step` apart: as many decimals as the step needs, thousands as "k" and
/// millions as "M" (12000 with step 2000 -> "12k", 0.25 with step 0.05 -> "0.25").
std::string tick_text(double value, double step);

/// `utf8` for OpenCV's ASCII fonts: the symbols plots use spelled out (M²VAE -> M2VAE, ± -> +/-,
/// μ -> mu, σ -> sigma, λ -> lambda, → -> ->, · -> *, − -> -), any other non-ASCII character '?'.
std::string plot_text(const std::string& utf8);

}  // namespace m2as::trainers
