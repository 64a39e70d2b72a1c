#pragma once
// The batch's results file (fits.json) and its resume state. Every checkpoint and the end of
// the forward pass write the file with the forward pass's state (the frames and the last fits
// the prediction uses, exactly as computed; the wingbeat period, the last costs and overlaps),
// so that a resumed run continues from the last checkpoint and computes exactly what an
// uninterrupted run does. The final results drop the exact frames and write a CSV beside.

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/kinematic_series.h"
#include "fitting/tracker.h"

namespace wingbeat::fitting {

// The forward pass's state between two frames: everything the next frame's fit starts from.
struct ForwardState {
  int first = 0;                // the range's first frame (the automatic search may move it)
  size_t frames = 0;            // the series' frames it belongs to
  bool done = false;            // the forward pass is complete
  bool complete = false;        // the whole run is (the file holds its final results)
  bool second_attempt = false;  // in the run again both ways (backward_if_inconsistent)
  TrackState track;
  double period_frames = 0;  // from the wingbeats fitted so far (0: not known yet)
  double psi_ref[2] = {0, 0};
  ModelParameters start_params;
};

class ResultsFile {
 public:
  // `inputs`: what the results depend on (FitBatchOptions::inputs), stored and checked.
  ResultsFile(std::filesystem::path output, std::map<std::string, std::string> inputs);

  // Whether the file to resume was written in a run's second attempt.
  static bool InSecondAttempt(const std::filesystem::path& output);

  // The file to resume, checked against the inputs and --first: its frames up to the last
  // checkpoint as fitted (those after it are fitted again) into *series, and the forward state
  // there (complete: the file holds the final results, *series those).
  ForwardState Resume(const std::optional<int>& first_frame, KinematicSeries* series);
  // Nothing fitted yet: a resume of a stop before the first checkpoint starts afresh.
  void Start(const ForwardState& state);
  // Writes the series with its forward state.
  void Checkpoint(const KinematicSeries& series, const ForwardState& state);
  // A run stopped between checkpoints: every frame fitted, with the last checkpoint's state.
  void WriteStopped(const KinematicSeries& series) const;
  // The final results (state complete) and the CSV beside them.
  void WriteFinal(const KinematicSeries& series, ForwardState state) const;

 private:
  nlohmann::json Write(const KinematicSeries& series, const ForwardState& state) const;

  std::filesystem::path output_;
  std::map<std::string, std::string> inputs_;
  nlohmann::json checkpoint_;  // the last checkpoint written (or read)
};

}  // namespace wingbeat::fitting
