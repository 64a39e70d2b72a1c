#pragma once
// Figures of an aerodynamic result (solver_bridge/aero.h), PNG + SVG from one QPainter drawing,
// headless like plots.h:
//  - forces: vertical force, horizontal force, lift and drag of one wing vs t/T, with the
//            phases shaded (the seed's Figure 11 a–d), optional comparison result dashed;
//  - power:  aerodynamic power of one wing vs t/T (Figure 16);
//  - force vectors: the stroke diagram (wing section at r₂ on the insect's X–Z plane, anterior
//            to the left) with the wing force vector at equidistant instants (Figure 11e).

#include <filesystem>
#include <vector>

#include "solver_bridge/aero.h"

namespace wingbeat::plots {

struct AeroPlotOptions {
  int width = 1000;
  int height = 760;
  int vector_instants = 20;
};

std::vector<std::filesystem::path> PlotAeroForces(const aero::AeroResult& r,
                                                  const std::filesystem::path& stem,
                                                  const aero::AeroResult* comparison = nullptr,
                                                  const AeroPlotOptions& options = {});
std::vector<std::filesystem::path> PlotAeroPower(const aero::AeroResult& r,
                                                 const std::filesystem::path& stem,
                                                 const AeroPlotOptions& options = {});
std::vector<std::filesystem::path> PlotForceVectors(const aero::AeroCase& c,
                                                    const aero::AeroResult& r,
                                                    const std::filesystem::path& stem,
                                                    const AeroPlotOptions& options = {});

}  // namespace wingbeat::plots
