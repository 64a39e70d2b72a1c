#pragma once
// Figures of an analysis, each written as PNG (QImage) and SVG (QSvgGenerator) from the same
// QPainter drawing code, headless (a QGuiApplication on the "offscreen" platform is created on
// first use when none exists; no display needed):
//  - angles:         φ, ψ, θ of one wing vs t/T, mean ± s.d. bands (the seed's Figure 6a);
//  - bending:        d_m/R vs t/T, mean ± s.d. (Figure 6b);
//  - fold:           the hindwing fold γ vs t/T, mean ± s.d. (beside the bending);
//  - stroke diagram: the wing-tip path on the insect's X–Z plane with the chord at 20
//                    equidistant instants and a dot on the leading edge, the wing root and the
//                    stroke plane (Figure 7); anterior (−X) to the left, as in the paper.
// All from the mean ± s.d. curves over t/T of AnalysisResult.

#include <filesystem>
#include <vector>

#include "core/analysis.h"

namespace wingbeat::plots {

struct PlotOptions {
  int width = 900;    // PNG pixels (the SVG uses the same user units)
  int height = 560;
  int stroke_diagram_instants = 20;
  void Check() const;
};

// Each writes `stem` + ".png" and `stem` + ".svg" and returns both paths.
std::vector<std::filesystem::path> PlotAngles(const AnalysisResult& r, Side side,
                                              const std::filesystem::path& stem,
                                              const PlotOptions& options = {});
std::vector<std::filesystem::path> PlotBending(const AnalysisResult& r, Side side,
                                               const std::filesystem::path& stem,
                                               const PlotOptions& options = {});
std::vector<std::filesystem::path> PlotFold(const AnalysisResult& r, Side side,
                                            const std::filesystem::path& stem,
                                            const PlotOptions& options = {});
std::vector<std::filesystem::path> PlotStrokeDiagram(const AnalysisResult& r, Side side,
                                                     const std::filesystem::path& stem,
                                                     const PlotOptions& options = {});

// The file stems WriteAnalysisPlots uses in `dir`: angles_right, angles_left, bending_right,
// bending_left, fold_right, fold_left, stroke_diagram_right, stroke_diagram_left.
std::vector<std::string> AnalysisPlotStems();
// All of the above for both wings into `dir` (created): returns every file written.
std::vector<std::filesystem::path> WriteAnalysisPlots(const AnalysisResult& r,
                                                      const std::filesystem::path& dir,
                                                      const PlotOptions& options = {});

}  // namespace wingbeat::plots
