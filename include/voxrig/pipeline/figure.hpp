#pragma once
// Figure sheets like the paper's Fig. 1 (skeletons at several thinness values) and Fig. 2
// (skeleton trees for several alpha), and the self-contained HTML report.
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/render/image.hpp"

namespace voxrig {

enum class FigureKind { thinness, alpha };

struct FigureOptions {
  FigureKind kind = FigureKind::thinness;
  std::vector<double> values;    // TP values (chamfer units) or alpha values ([0, 1])
  double thinness = 2.0;         // for alpha sheets
  double alpha = 0.9;            // for thinness sheets
  int panel = 400;               // panel edge, pixels
  double azimuth = 35, elevation = 25;  // degrees
  SegmentRule rule;
  void validate() const;         // throws InvalidArgument
};

/// Labelled side-by-side panels of the object with its skeleton (thinness) or tree (alpha).
Image make_figure(const AnyGrid& volume, const FigureOptions& opt, Progress& progress = null_progress());

struct ReportOptions {
  double thinness = 2.0;  // chamfer units
  double alpha = 0.9;
  SegmentRule rule;
  std::string title = "voxrig report";
  int image = 420;        // picture edge, pixels
};

/// One self-contained HTML page (pictures embedded as PNG data URIs): the volume's facts, the
/// skeleton and tree for the parameters, the regrowth quality of the TP and lossless skeletons,
/// a thinness sweep (skeletal voxels, missing voxels and Dice against TP from 0 to the bound, for
/// the plain and lossless skeletons: inline SVG charts and their numbers) and the stage timings.
std::string make_report(const AnyGrid& volume, const std::string& name, const ReportOptions& opt,
                        Progress& progress = null_progress());

/// Base64 of bytes (for data URIs).
std::string base64(const std::vector<std::uint8_t>& bytes);

}  // namespace voxrig
