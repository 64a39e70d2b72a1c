#include "fitting/pass_merge.h"

#include <algorithm>
#include <cmath>

#include "core/conventions.h"
#include "core/error.h"
#include "fitting/batch_common.h"

namespace wingbeat::fitting {
namespace {

// The merge refits a frame's candidates where a wing differs by more than this between them,
// and adds a start only where it is this far from every other.
constexpr double kMergeApartDeg = 5;

// Adds `p` to `starts` where its wings are apart from every start's.
void AddIfNew(const ModelParameters& p, std::vector<ModelParameters>* starts) {
  bool is_new = true;
  for (const ModelParameters& s : *starts) is_new = is_new && WingsApart(p, s, kMergeApartDeg);
  if (is_new) starts->push_back(p);
}

// The dynamic programme over the frames `seq` (indices into `candidates`, ≥ 3), states =
// (previous, current); writes each one's chosen candidate into *choice.
class SmoothestSequence {
 public:
  using Candidate = PassMerge::Candidate;
  SmoothestSequence(const std::vector<std::vector<Candidate>>& candidates,
                    const std::vector<int>& seq, double lambda)
      : candidates_(candidates), seq_(seq), lambda_(lambda) {}

  void Solve(std::vector<int>* choice) {
    const size_t m = seq_.size();
    best_.resize(m);
    from_.resize(m);
    const auto& c0 = at(0);
    const auto& c1 = at(1);
    best_[1].assign(c0.size(), std::vector<double>(c1.size()));
    from_[1].assign(c0.size(), std::vector<int>(c1.size(), -1));
    for (size_t a = 0; a < c0.size(); ++a)
      for (size_t b = 0; b < c1.size(); ++b) best_[1][a][b] = c0[a].cost + c1[b].cost;
    for (size_t t = 2; t < m; ++t) Step(t);
    Backtrack(choice);
  }

 private:
  const std::vector<Candidate>& at(size_t t) const { return candidates_[seq_[t]]; }

  double Departure(const Candidate& a, const Candidate& b, const Candidate& c) const {
    double sum = 0;
    for (int w = 0; w < 2; ++w) {
      const Eigen::Matrix3d ra = a.parameters.WorldFromWing(w), rb = b.parameters.WorldFromWing(w);
      const Eigen::Matrix3d predicted = rb * ra.transpose() * rb;
      const double deg = RadToDeg(RotationAngle(predicted, c.parameters.WorldFromWing(w)));
      sum += deg * deg;
    }
    return lambda_ * sum;
  }

  // best_[t][a][b]: the lowest total over seq[0..t] ending in candidate a at seq[t−1] and b at
  // seq[t]; from_[t][a][b]: the candidate at seq[t−2] it came from.
  void Step(size_t t) {
    const auto& ca = at(t - 2);
    const auto& cb = at(t - 1);
    const auto& cc = at(t);
    best_[t].assign(cb.size(), std::vector<double>(cc.size(), INFINITY));
    from_[t].assign(cb.size(), std::vector<int>(cc.size(), -1));
    for (size_t b = 0; b < cb.size(); ++b)
      for (size_t c = 0; c < cc.size(); ++c)
        for (size_t a = 0; a < ca.size(); ++a) {
          const double v = best_[t - 1][a][b] + cc[c].cost + Departure(ca[a], cb[b], cc[c]);
          if (v < best_[t][b][c]) {
            best_[t][b][c] = v;
            from_[t][b][c] = static_cast<int>(a);
          }
        }
  }

  void Backtrack(std::vector<int>* choice) const {
    const size_t m = seq_.size();
    size_t bb = 0, bc = 0;
    for (size_t b = 0; b < best_[m - 1].size(); ++b)
      for (size_t c = 0; c < best_[m - 1][b].size(); ++c)
        if (best_[m - 1][b][c] < best_[m - 1][bb][bc]) {
          bb = b;
          bc = c;
        }
    (*choice)[seq_[m - 1]] = static_cast<int>(bc);
    (*choice)[seq_[m - 2]] = static_cast<int>(bb);
    for (size_t t = m - 1; t >= 2; --t)
      (*choice)[seq_[t - 2]] = from_[t][(*choice)[seq_[t - 1]]][(*choice)[seq_[t]]];
  }

  const std::vector<std::vector<Candidate>>& candidates_;
  const std::vector<int>& seq_;
  double lambda_;
  std::vector<std::vector<std::vector<double>>> best_;
  std::vector<std::vector<std::vector<int>>> from_;
};

}  // namespace

void MergeOptions::Check() const {
  if (!(smoothness_weight >= 0))
    throw MakeError("fit: merge.smoothness_weight must be ≥ 0, got ", smoothness_weight);
}

PassMerge::PassMerge(BatchFrames* frames, const FrameFitter* fitter, MergeOptions options,
                     double overlap_tolerance, int threads)
    : frames_(frames),
      fitter_(fitter),
      options_(options),
      overlap_tolerance_(overlap_tolerance),
      threads_(threads) {
  options_.Check();
}

std::vector<ModelParameters> PassMerge::Starts(
    const std::vector<FrameKinematics>& frames,
    const std::vector<std::optional<ModelParameters>>& back, int i, int period, double beta,
    const Eigen::Vector3d& up) const {
  const int n = static_cast<int>(frames.size());
  const FrameKinematics& f = frames[i];
  std::vector<ModelParameters> starts;
  if (f.valid) starts.push_back(ModelParameters::FromFrame(f, beta, up));
  if (back[i] && (!f.valid || WingsApart(starts.front(), *back[i], kMergeApartDeg))) {
    if (f.valid)
      for (int w = 0; w < 2; ++w) {
        ModelParameters mix = starts.front();
        mix.wing_rotation[w] = back[i]->wing_rotation[w];
        mix.wing_bend[w] = back[i]->wing_bend[w];
        starts.push_back(mix);
      }
    starts.push_back(*back[i]);
  }
  if (starts.empty()) return starts;
  // The wings one wingbeat before and after (both passes), with this frame's body: where both
  // passes went the same wrong way for a few frames, the same phase of a neighbouring wingbeat
  // often did not, and the programme can take the whole stretch from there.
  const ModelParameters body_from = starts.front();  // a copy: the pushes may move `starts`
  for (int j : {i - period, i + period}) {
    if (period <= 0 || j < 0 || j >= n || frames[j].frame != f.frame + (j - i)) continue;
    std::vector<ModelParameters> sources;
    if (frames[j].valid) sources.push_back(ModelParameters::FromFrame(frames[j], beta, up));
    if (back[j]) sources.push_back(*back[j]);
    for (const ModelParameters& src : sources) {
      ModelParameters p = body_from;
      p.wing_rotation = src.wing_rotation;
      p.wing_bend = src.wing_bend;
      AddIfNew(p, &starts);
    }
  }
  // The pass's fit with one wing replaced by the mirror image of the other: a wing lost for a
  // few frames (edge-on behind the body on a turned rig) while the other is well seen gets a
  // start on its own branch. Only a start: the images decide.
  for (int w = 0; w < 2; ++w) AddIfNew(MirroredWing(body_from, w, beta, up), &starts);
  return starts;
}

std::vector<PassMerge::Candidate> PassMerge::Refit(int k,
                                                   const std::vector<ModelParameters>& starts,
                                                   std::vector<FrameFitResult>* refits) {
  const std::vector<Silhouette> wide = frames_->Silhouettes(k, nullptr);
  refits->resize(starts.size());
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int c = 0; c < static_cast<int>(starts.size()); ++c)
    (*refits)[c] = fitter_->Fit(wide, starts[c], &starts[c]);
  double top = 0;
  for (const auto& r : *refits)
    if (r.flag.empty()) top = std::max(top, MeanOverlap(r));
  std::vector<Candidate> candidates;
  for (size_t c = 0; c < refits->size(); ++c)
    if ((*refits)[c].flag.empty() && MeanOverlap((*refits)[c]) >= top - overlap_tolerance_)
      candidates.push_back({(*refits)[c].parameters, (*refits)[c].cost, static_cast<int>(c)});
  return candidates;
}

std::vector<int> PassMerge::Choose(const std::vector<std::vector<Candidate>>& candidates) const {
  const int n = static_cast<int>(candidates.size());
  std::vector<int> seq;
  for (int i = 0; i < n; ++i)
    if (!candidates[i].empty()) seq.push_back(i);
  std::vector<int> choice(n, 0);
  if (seq.size() >= 3) {
    SmoothestSequence(candidates, seq, options_.smoothness_weight).Solve(&choice);
    return choice;
  }
  for (int i : seq)
    for (size_t c = 1; c < candidates[i].size(); ++c)
      if (candidates[i][c].cost < candidates[i][choice[i]].cost) choice[i] = static_cast<int>(c);
  return choice;
}

int PassMerge::Merge(const std::vector<std::optional<ModelParameters>>& back, double period_frames,
                     const Eigen::Vector3d& up, KinematicSeries* series) {
  const double beta = series->beta_ref;
  std::vector<FrameKinematics>& frames = series->frames;
  const int n = static_cast<int>(frames.size());
  const int period = static_cast<int>(std::lround(period_frames));
  std::vector<std::vector<Candidate>> candidates(n);
  std::vector<std::vector<FrameFitResult>> refits(n);
  for (int i = 0; i < n; ++i) {
    const std::vector<ModelParameters> starts = Starts(frames, back, i, period, beta, up);
    if (starts.empty()) continue;
    if (frames[i].valid && starts.size() == 1)
      candidates[i].push_back({starts.front(), 0, -1});
    else
      candidates[i] = Refit(frames[i].frame, starts, &refits[i]);
  }
  const std::vector<int> choice = Choose(candidates);
  int merged = 0;
  double psi_ref[2] = {NAN, NAN};
  for (int i = 0; i < n; ++i) {
    FrameKinematics& f = frames[i];
    if (!candidates[i].empty()) {
      const Candidate& chosen = candidates[i][choice[i]];
      // Index 0 of the refits is the forward fit (when there was one): keep it as it stands.
      const bool forward_kept = chosen.fit < 0 || (f.valid && chosen.fit == 0);
      if (!forward_kept) {
        StoreFit(refits[i][chosen.fit], beta, up, std::isfinite(psi_ref[0]) ? psi_ref : nullptr,
                 &f);
        ++merged;
      }
    }
    if (f.valid) {
      for (int w = 0; w < 2; ++w) {
        if (std::isfinite(psi_ref[w])) f.wings[w].psi = UnwrapNear(f.wings[w].psi, psi_ref[w]);
        psi_ref[w] = f.wings[w].psi;
      }
    }
  }
  return merged;
}

ModelParameters MirroredWing(const ModelParameters& p, int to, double beta,
                             const Eigen::Vector3d& up) {
  FrameKinematics f;
  p.ToFrame(beta, up, &f);
  const WingFrame& from = f.wings[1 - to];
  WingFrame& mirrored = f.wings[to];
  mirrored.phi = from.phi;
  mirrored.theta = from.theta;
  mirrored.psi = from.psi;
  mirrored.d_max_mm = from.d_max_mm;
  mirrored.gamma = from.gamma;
  ModelParameters m = ModelParameters::FromFrame(f, beta, up);
  m.body_rotation = p.body_rotation;
  m.body_translation = p.body_translation;
  m.wing_rotation[1 - to] = p.wing_rotation[1 - to];
  m.wing_bend[1 - to] = p.wing_bend[1 - to];
  return m;
}

}  // namespace wingbeat::fitting
