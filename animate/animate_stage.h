// The `facecap animate SESSION` stage: influence weights
// (interpolate/influence.h) trained on the session's tracked performance, and every vertex of every
// frame reconstructed from feature-point trajectories.
//
// Reads (inside SESSION)
//   reconstruct/sequence.ply + sequence.pc2   the training data: the tracked range-of-motion take
//                                             (mm), every frame (`facecap reconstruct` writes it)
//   select/feature_points.json                the feature points: their vertices in that topology
//                                             and their marker names (`facecap select`)
// and the trajectories to animate, one of
//   (default)          the feature points' own trajectories, sampled from the tracked sequence
//   --trajectories C3D a C3D file whose marker labels are the feature points' (FeaturePointLabels:
//                      landmark names, else FP0001, ... as `facecap export` writes them), in any
//                      order; POINT:UNITS mm, cm or m (converted to mm); frame rate and first
//                      frame from the file
//   --sequence PLY [--pc2 PC2]  another capture of the same face in the same topology (the same
//                      vertex count and triangles as reconstruct/sequence.ply); its feature
//                      vertices are sampled, and the result is also measured against it
//
// Writes SESSION/animate/ (or --out) as a whole (StagingFolder: a failure leaves it as it was):
//   weights.bin          the influence weights trained on every tracked frame
//                        (WriteInfluenceWeights)
//   animate.json         options, counts, the fit (below), stored bytes, compression, timings
//   sequence.ply + .pc2  the reconstructed dense sequence: the tracked topology (its first
//                        reconstructed frame) and every frame, mm, PC2 start frame and rate of the
//                        trajectories
//
// Fit (millimetres; per vertex and frame, the distance between the reconstruction and the tracked
// vertex; RMS, 95th percentile (nearest rank), max):
//   training frames   the stored weights (trained on every frame) reconstructing every training
//                     frame from its own feature points: how well the model fits its data
//   left-out frames   weights trained on every frame except every holdout_every-th (frames r-1,
//                     2r-1, ...), reconstructing those frames: the error on frames the weights
//                     have not seen. Only a measurement: the stored weights are the refit on all
//                     frames. Not measured when holdout_every = 0 or the remaining frames are
//                     fewer than 3k + 1
// Compression of the animated take: its full positions (frames x V x 3 float32) against its
// trajectories (frames x N x 3 float32) plus weights.bin; per frame alone V / N.
//
// Errors: one exception each (the CLI prints one line, exits 1) and nothing written: a missing
// input names the stage that writes it (IoError); feature points outside the tracked topology, or
// whose recorded positions are not on it, and another capture of another topology (TopologyError);
// fewer tracked frames than the 3k + 1 that k needs, a C3D whose markers are not the feature
// points (the first missing or extra label and both counts), a C3D marker without a valid
// position in some frame (NaN, or flagged invalid), unknown units (InvalidInput).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/option_table.h"
#include "interpolate/influence.h"

namespace facecap {

// The stage's options: the weights' own (k, regularization, stable_fraction; AnimateOptions
// documents them and their measured defaults) and the stage's.
struct AnimateStageOptions : AnimateOptions {
  // Every r-th tracked frame is left out of a first fit to measure the error on unseen frames
  // (the stored weights are then trained on every frame); 0 = no such measurement. 5 as in
  // `facecap evaluate animate` (12 of the default session's 60 frames).
  int holdout_every = 5;
  // A feature point whose recorded position lies farther than this from its vertex in every
  // tracked frame belongs to another mesh (mm).
  double max_point_offset_mm = 1.0;
  // Throws InvalidInput naming the field and the bad value.
  void Check() const;
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<AnimateStageOptions>& Describe();
};

struct AnimateJob {
  std::string session;       // the session folder
  std::string out_dir;       // "" = SESSION/animate
  bool force = false;        // write into an out_dir with other files, beside them
  std::string trajectories;  // a .c3d file, or "" (see the top of this file)
  std::string sequence;      // another capture of the same face (a mesh, folder or glob), or ""
  std::string cache;         // the PC2 of `sequence`, or ""
  AnimateStageOptions options;
  void Check() const;  // throws InvalidInput / IoError
};

// Vertex distances over a set of frames, mm (frames = 0: not measured).
struct AnimateFit {
  int frames = 0;
  double rms_mm = 0, p95_mm = 0, max_mm = 0;
};

struct AnimateResult {
  std::string session;
  std::string out_dir;
  std::string source;       // "tracked", "c3d" or "sequence"
  std::string source_path;  // the C3D or sequence; the tracked PC2 by default
  int num_vertices = 0;
  int num_points = 0;
  int k = 0;  // used: min(options.k, points)
  int training_frames = 0;
  int frames = 0;  // reconstructed
  double frame_rate = 0;
  float start_frame = 0;  // the output PC2's start frame
  double mm_per_unit = 1;
  AnimateStageOptions options;

  AnimateFit fit;                 // stored weights, every training frame
  AnimateFit left_out;            // weights without every holdout_every-th frame, on those
  int left_out_training_frames = 0;
  std::string left_out_note;      // why left_out was not measured
  AnimateFit against_sequence;    // --sequence: the reconstruction against that capture

  int64_t weights_bytes = 0;
  int64_t trajectory_bytes = 0;  // frames x N x 12
  int64_t full_bytes = 0;        // frames x V x 12
  double compression = 0;        // full / (trajectories + weights)
  double compression_per_frame = 0;  // V / N

  double seconds_read = 0, seconds_left_out = 0, seconds_train = 0, seconds_reconstruct = 0,
         seconds_write = 0, seconds_total = 0;
  std::vector<std::pair<std::string, int64_t>> files;  // name inside out_dir, bytes

  // The summary `facecap animate` prints.
  std::string ToText() const;
};

// Reads the inputs, checks them, trains, reconstructs and writes out_dir as described above.
// Nothing is written unless everything succeeded.
AnimateResult RunAnimate(const AnimateJob& job);

}  // namespace facecap
