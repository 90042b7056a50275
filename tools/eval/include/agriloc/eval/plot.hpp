#pragma once
// SVG plots like the paper's Fig. 4/5: for every estimate a row of two panels,
// (a) the ground truth and the estimate coloured by APE, (b) coloured by RPE
// (each RPE pair's segment coloured by its error), each with a colour bar
// (blue = low, red = high, the panel's min..max) and the map underneath.
//
// The map (optional) is embedded once as a downsampled greyscale BMP data URI
// (occupied cells dark; a block is as dark as its darkest cell) and reused by
// every panel; without a map the view is the trajectories' bounding box.
// The SVG is self-contained and renders in any browser. Offline code.

#include <string>
#include <vector>

#include "agriloc/core/occupancy_grid.hpp"
#include "agriloc/eval/report.hpp"

namespace agriloc::eval {

struct PlotOptions {
  const OccupancyGrid* map{nullptr};  ///< drawn underneath if set
  int panel_px{640};                  ///< panel width in pixels
  int max_map_px{800};                ///< longest side of the embedded raster
  std::string title{};                ///< optional title above the panels
};

/// The SVG document.
[[nodiscard]] std::string plot_svg(const std::vector<LabelledResult>& results, const PlotOptions& options);

/// Write plot_svg() to `path`; throws std::runtime_error naming the file.
void write_plot(const std::string& path, const std::vector<LabelledResult>& results, const PlotOptions& options);

}  // namespace agriloc::eval
