// PNG plots drawn with OpenCV (no plotting library): scatter panels for latent spaces and line
// plots for metrics against epochs / steps.
#pragma once

#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace m2as::trainers {

/// One scatter panel: 2-D points [N, 2] coloured by integer class [N].
struct ScatterPanel {
  std::string title;
  torch::Tensor points;  // float [N, 2]
  torch::Tensor labels;  // int64 [N]
};

/// The colour {r, g, b} of class `label` (and of series number `label` in plot_lines): a fixed
/// palette of 12 distinct colours, cycled.
std::array<uint8_t, 3> class_colour(int64_t label);

/// Draws the panels in a grid (all panels share the axis range of the union of their points),
/// with a class colour legend, and writes a PNG. Throws m2as::Error if it cannot be written.
void plot_scatter_panels(const std::vector<ScatterPanel>& panels, const std::string& path, int panel_size = 360);

/// One curve: y against x.
struct Series {
  std::string name;
  std::vector<double> x, y;
};

/// Line plot of several curves with axes, ticks, labels and a legend, written as PNG.
/// Non-finite values are skipped.
void plot_lines(const std::vector<Series>& series, const std::string& title, const std::string& xlabel,
                const std::string& path, int width = 800, int height = 500);

}  // namespace m2as::trainers
