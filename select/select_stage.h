// The `facecap select` stage: feature points on a mesh sequence (or a single mesh) with its
// characteristic points. Reads the sequence, finds the scale, analyses every frame (curvature,
// HK classes, segments), refines the segment edges with the range of motion, selects N points,
// writes feature_points.json, segments.ply, curvature.ply, report.json and selection.png.
//
// Strategy rom-greedy (SelectionStrategy::kRomGreedy, interpolate/greedy_placement.h): the layout
// for the training-free interpolant, as `facecap evaluate animate` makes it. The training frames
// are every frame of the sequence (the range of motion, PrepareGreedyFrames), the neutral its first
// frame, the fixed points the characteristic points, the interpolant RbfOptions' defaults
// (biharmonic) on the uncut edge graph, N = selection.num_points. Roles in feature_points.json:
// landmark, farthest (the base), greedy (added by a round). The curvature, segments and picture
// are made as for the other strategies (the picture shows the segments the layout ignores).
// A one-frame sequence is refused (InvalidInput: it needs a range of motion).
#pragma once

#include <optional>
#include <string>

#include "core/option_table.h"
#include "core/sequence.h"
#include "interpolate/greedy_placement.h"
#include "select/range_of_motion.h"
#include "select/selection.h"
#include "select/sequence_analysis.h"

namespace facecap {

enum class RangeOfMotionMode {
  kAuto,  // refine when the sequence has more than one frame and characteristic points exist
  kOn,    // refine; an error for a one-frame sequence
  kOff,
};
RangeOfMotionMode ParseRangeOfMotionMode(const std::string& text);  // auto|on|off

// What the stage reads and where it writes: the flags of `facecap select` without a session, or
// the session's files (pipeline/stage_options.h: SessionSelectInputs).
struct SelectInputs {
  std::string sequence;   // a mesh, a folder of meshes or a glob ("frames/*.ply")
  std::string cache;      // optional PC2 with the frames of a topology mesh
  std::string landmarks;  // landmarks.json: the characteristic points (and the scale)
  // Scale: explicit, else the landmarks' mm_per_unit, else the inner eye corners with
  // `intercanthal_mm` or the population mean of configs/anthropometry.yaml.
  std::optional<double> mm_per_unit;
  std::optional<double> intercanthal_mm;
  std::string population;
  FrameRange frames;
  std::string out_dir;
  // Write into an existing out_dir that holds other files, beside them (core/output_folder.h).
  bool force = false;
  // The flag that named out_dir, for messages ("--out"; "" for a session's select/).
  std::string out_flag = "--out";

  void Check() const;  // throws InvalidInput
};

// How the stage selects: session.yaml's select: section and the flags of `facecap select`.
struct SelectOptions {
  SelectionOptions selection;
  SequenceAnalysisOptions analysis;
  RangeOfMotionOptions range_of_motion;
  RangeOfMotionMode range_of_motion_mode = RangeOfMotionMode::kAuto;
  GreedyPlacementOptions greedy;  // the rom-greedy strategy (its defaults: the evaluation's)
  bool write_picture = true;

  void Check() const;  // throws InvalidInput
  // Its fields with their ranges and help (core/option_table.h).
  static const OptionTable<SelectOptions>& Describe();
};

// What the rom-greedy strategy measured (residuals in mm, per vertex and selection frame, against
// the denoised selection frames).
struct RomGreedySummary {
  int selection_frames = 0;  // after subsampling
  int modes_kept = 0, modes_total = 0;
  double noise_sigma_mm = 0;  // estimated per coordinate
  int base_points = 0;        // the characteristic points and the farthest points
  std::vector<int> round_points;        // points at each round's start
  std::vector<double> round_rms_mm;     // that layout's residual
  double final_rms_mm = 0;              // the residual of the N-point layout itself
  double seconds_frames = 0, seconds_rounds = 0, seconds_final = 0;
};

struct SelectResult {
  Selection selection;
  Segmentation segments;
  SequenceAnalysis analysis;
  RangeOfMotionResult range_of_motion;
  RomGreedySummary rom_greedy;  // the rom-greedy strategy only
  bool refined = false;
  double mm_per_unit = 0;
  std::string scale_source;
  int num_frames = 0;
  int num_vertices = 0;
  double coverage_radius_mm = 0;      // largest geodesic distance to the nearest point
  double coverage_bound_mm = 0;       // 2 sqrt(area / N)
  double seconds_read = 0, seconds_analysis = 0, seconds_refine = 0, seconds_select = 0,
         seconds_write = 0;
  std::string ToText() const;
};

// Runs the stage without writing anything (for tests and for callers that write elsewhere).
SelectResult ComputeSelection(const SelectInputs& inputs, const SelectOptions& options);
// Runs the stage and writes its outputs into inputs.out_dir as a whole (core/output_folder.h: a
// folder facecap select did not write is refused unless inputs.force; the inputs may not lie in
// it). Nothing is written unless the computation succeeded; a failure leaves out_dir as it was.
SelectResult RunSelect(const SelectInputs& inputs, const SelectOptions& options);

}  // namespace facecap
