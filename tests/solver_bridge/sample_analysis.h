#pragma once
// The analysis of the sample recording's ground truth, computed once per test binary: the
// kinematics the aero tests build their cases from.

#include "core/analysis.h"
#include "core/morphology.h"
#include "core/truth_io.h"
#include "tests/test_support.h"

namespace wingbeat::test {

inline const AnalysisResult& SampleAnalysis() {
  static const AnalysisResult a = [] {
    const auto dir = SourceDir() / "sample_frames";
    const KinematicSeries s = LoadKinematicsOrTruth(dir / "truth" / "truth.json");
    const Morphology m = Morphology::Load(dir / "morphology.json");
    return Analyse(s, m, AnalysisOptions{});
  }();
  return a;
}

}  // namespace wingbeat::test
