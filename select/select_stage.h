// The `facecap select` stage: feature points on a mesh sequence (or a single mesh) with its
// characteristic points. Reads the sequence, finds the scale, analyses every frame (curvature,
// HK classes, segments), refines the segment edges with the range of motion, selects N points,
// writes feature_points.json, segments.ply, curvature.ply, report.json and selection.png.
#pragma once

#include <optional>
#include <string>

#include "core/sequence.h"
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

struct SelectJob {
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
  SelectionOptions selection;
  SequenceAnalysisOptions analysis;
  RangeOfMotionOptions range_of_motion;
  RangeOfMotionMode range_of_motion_mode = RangeOfMotionMode::kAuto;
  bool write_picture = true;

  void Check() const;  // throws InvalidInput
};

struct SelectResult {
  Selection selection;
  Segmentation segments;
  SequenceAnalysis analysis;
  RangeOfMotionResult range_of_motion;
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
SelectResult ComputeSelection(const SelectJob& job);
// Runs the stage and writes its outputs into job.out_dir (created when missing). Nothing is
// written unless the computation succeeded; each file is written atomically.
SelectResult RunSelectJob(const SelectJob& job);

}  // namespace facecap
