// `facecap evaluate animate SESSION`: how well each feature-point selection strategy carries the
// dense motion of a synthetic session, trained (interpolate/influence.h) and training-free
// (interpolate/rbf.h), against the ground truth. It is built this way because a performance mixed
// from a few linear fields is low rank: trained on its own frames, any 0.5 % of the vertices
// reconstructs it almost exactly, and with noise every layout sits at the same noise floor; the
// choice of points shows only without training, near the mouth and eyes. Hence a second
// performance, measurement noise on the training data, the error near the mouth and eyes apart
// from the rest, and the training-free reconstruction beside the trained (docs/animate.md).
//
// Reads (ground truth only: the evaluation measures animate, not reconstruction)
//   SESSION/ground_truth/sequence.ply + sequence.pc2   the range-of-motion performance (mm)
//   SESSION/ground_truth/heldout/sequence.pc2          the speech-like performance, same face
//   SESSION/ground_truth/landmarks.json                characteristic points; regions and scale
//
// Protocol.
//   training   the range-of-motion frames except every `rom_test_every`-th (frames r-1, 2r-1,
//              ...), with Gaussian noise of `noise_mm` per coordinate (seeded) added; the
//              selection (every strategy) and the trained weights see only these
//   held-out   the speech-like performance (the main figures) and the left-out range-of-motion
//              frames (the extra column): the true feature-point trajectories of those frames
//              (noise-free) are the input, every vertex of every frame the reference
//   strategies paper-area, paper-motion (select/, the paper's method with area or motion quotas),
//              rom-greedy (interpolate/greedy_placement.h: facecap's layout for the training-free
//              interpolant, greedy on its residual over the training frames), fps, random
//              (select/'s baselines), deim (interpolate/sensor_placement.h); all keep the
//              characteristic points; N = percents of the vertex count, including them
//   training-free  interpolate/rbf.h (biharmonic by default) from the same points; its neutral
//              is the true frame 0 (sequence.ply: a neutral scan, no training frames)
//   geodesics  the k nearest points of the trained weights and the training-free interpolant follow
//              the edges of the neutral without those across the closed mouth and eyes
//              (interpolate/geodesic_cut.h, from the landmarks) when `cut` asks for it (off
//              by default)
//   regions    mouth: vertices within mouth_radius_mm (Euclidean, neutral) of either cheilion;
//              eyes: within eye_radius_mm of any endo- or exocanthion
//   errors     per vertex and frame, the distance to the truth (mm): RMS, 95th percentile, max;
//              KG error (Karni & Gotsman 2004) 100 ||X^ - X||_F / ||X - mean_t(X)||_F
//   compression  full positions of the speech take (frames x V x 3 float32) against feature
//              trajectories (frames x N x 3 float32) plus the stored weights (trained) or the
//              neutral mesh positions (training-free)
// Writes SESSION/evaluation/animate/{evaluation.json, error_vs_n.png} through a staging folder.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/option_table.h"
#include "interpolate/geodesic_cut.h"
#include "interpolate/greedy_placement.h"
#include "interpolate/influence.h"
#include "interpolate/rbf.h"
#include "interpolate/sensor_placement.h"
#include "select/range_of_motion.h"
#include "select/sequence_analysis.h"

namespace facecap {

struct AnimateEvaluationOptions {
  // N as percentages of the vertex count.
  std::vector<double> percents = {0.5, 1.0, 2.0, 5.0};
  // Any of paper-area, paper-motion, rom-greedy, fps, random, deim.
  std::vector<std::string> strategies = {"paper-area", "paper-motion", "rom-greedy",
                                         "fps",        "random",       "deim"};
  // Gaussian noise added to every training coordinate, mm (sigma per axis), and its seed.
  double noise_mm = 0.1;
  uint32_t seed = 1;
  // Every r-th range-of-motion frame is held out of training (the extra column); 0 = none.
  int rom_test_every = 5;
  // Radii of the mouth and eye regions, mm.
  double mouth_radius_mm = 25.0;
  double eye_radius_mm = 15.0;
  // Selection sees the noisy training frames (as it would see a reconstruction); false: the
  // clean ones.
  bool noisy_selection = true;
  AnimateOptions animate;
  RbfOptions rbf;
  // Geodesics (the weights' k nearest points, the training-free interpolant) without the edges
  // across the closed mouth and eyes (interpolate/geodesic_cut.h). Off by default: on the default
  // session's left-out range-of-motion frames at 2 % (docs/animate.md) the cut made fps 0.054 ->
  // 0.059 mm trained and 0.120 -> 0.174 mm training-free: the synthetic face's mouth and eyes are
  // spanned by a sheet that the truth stretches as a membrane between the lips (and lids), and
  // the cut runs through it. The lips' skin itself gains (tests/interpolate/geodesic_cut_test.cc).
  GeodesicCutOptions cut{false, false};
  DeimOptions deim;
  GreedyPlacementOptions greedy;  // rom-greedy; its interpolant is `rbf` on the evaluation's graph
  SequenceAnalysisOptions analysis;
  RangeOfMotionOptions range_of_motion;
  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<AnimateEvaluationOptions>& Describe();
};

struct ErrorStats {
  double rms_mm = 0, p95_mm = 0, max_mm = 0, kg = 0;
};
struct RegionErrors {
  ErrorStats face, mouth, eyes;
};

struct AnimateEvaluationRow {
  std::string strategy;
  double percent = 0;
  int points = 0;
  RegionErrors trained;       // speech-like performance
  RegionErrors trained_rom;   // left-out range-of-motion frames
  RegionErrors rbf;           // training-free, speech-like performance
  RegionErrors rbf_rom;       // training-free, left-out range-of-motion frames
  double compression_trained = 0, compression_rbf = 0;
  int64_t weights_bytes = 0;
  // The layout: geodesic distance (cut graph, mm) from a vertex to its nearest point, mean and
  // max over the vertices (holes), and the smallest Euclidean distance between two points (mm).
  double coverage_mean_mm = 0, coverage_max_mm = 0, separation_min_mm = 0;
  int points_mouth = 0, points_eyes = 0;  // of the points, in the mouth and eye regions
  // select: the strategy; train: the weights; reconstruct: trained, every test frame;
  // rbf_setup: the training-free interpolant's system; rbf: its test frames.
  double seconds_select = 0, seconds_train = 0, seconds_reconstruct = 0;
  double seconds_rbf_setup = 0, seconds_rbf = 0;
};

struct AnimateGoal {
  std::string name;
  double value = 0;
  double limit = 0;
  bool pass = false;
  std::string detail;
};

struct AnimateEvaluation {
  std::string session;
  int vertices = 0;
  int training_frames = 0, rom_test_frames = 0, heldout_frames = 0;
  int mouth_vertices = 0, eye_vertices = 0;
  int cut_mouth_edges = 0, cut_eye_edges = 0;  // edges removed from the geodesic graph
  AnimateEvaluationOptions options;
  std::vector<AnimateEvaluationRow> rows;
  std::vector<AnimateGoal> goals;
  std::vector<std::string> findings;  // plain sentences: does the paper's strategy win?
  double seconds_analysis = 0, seconds_total = 0;
  std::string ToText() const;
};

// Runs the evaluation without writing anything. Throws IoError (missing ground truth, naming the
// file) or InvalidInput (bad options, too few frames, missing landmarks).
AnimateEvaluation EvaluateAnimate(const std::string& session,
                                  const AnimateEvaluationOptions& options);
// Runs it and writes `out_dir` (default SESSION/evaluation/animate) as a whole
// (core/output_folder.h; `force` writes beside files facecap did not write).
AnimateEvaluation RunAnimateEvaluation(const std::string& session,
                                       const AnimateEvaluationOptions& options,
                                       const std::string& out_dir = "", bool force = false);

}  // namespace facecap
