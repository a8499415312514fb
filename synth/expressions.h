// Expressions of the synthetic capture rig: a library of localized, muscle-like deformation
// fields of the canonical face in the manner of FACS action units (Ekman & Friesen), a model that
// poses a rest face from one weight per field, and timelines that drive it: a range-of-motion
// performance, a second, speech-like performance for held-out evaluation, and keyframes from a
// config. A handful of linear fields is not enough (such a performance is low rank: trained on
// it, any few vertices reconstruct it, so it cannot tell selections apart): this library has 46
// fields, nonlinear motion (the jaw rotates about a hinge, lids rotate about the eyeball, lips
// roll, brows slide over the skull) and fine wrinkles that appear with the expressions (forehead
// lines, glabella lines, crow's feet, nasolabial folds, bunny lines, perioral lines, chin
// dimpling). docs/expressions.md lists the fields, anchors and magnitudes.
//
// Frame and units: the face frame of synth/canonical_face.h, millimetres (origin between the
// inner eye corners, +x the face's own left, +y up, +z out of the face). "Left" in a field name
// is the face's own left (+x). Fields are placed by canonical landmarks (MediaPipe vertex ids), so
// they fit the canonical mesh and every refinement of it; a field's geometry is a smooth function
// of the rest position, so the same field on a finer mesh is the same deformation, sampled finer.
//
// Resolution: wrinkles are displacements along the rest normal evaluated per vertex, so they
// exist only where edges are short enough to sample them (about 4 edges per wavelength): forehead
// lines (9 mm apart) need edges of at most ~2 mm, glabella lines (5 mm wide) ~1.2 mm, crow's feet
// and perioral lines (3-5 mm apart) ~1 mm, the nasolabial fold (a furrow 7 mm wide) ~1.5 mm. The
// ~50 k refinement (RefineFace's default, 48 601 vertices) has mean edges of 1.7 mm on the
// forehead, 1.2 mm at the glabella, 0.75 mm at the outer eye corners, 0.64 mm around the
// nasolabial fold and 0.47 mm on the lips, and resolves them all; at ~12 k the forehead lines and
// the fold show, glabella lines and crow's feet only faintly; the 468-vertex canonical mesh shows
// none (the motion is the same on every mesh).
//
// Topology is never changed. The mouth is closed by 18 triangles on the inner lip contour and each
// eye by 14 on the lid contour (lm:: in synth/expression_geometry.h): those triangles (and, on a
// refined mesh, the vertices inside them) form a sheet between the two contours. Fields that
// move the upper and lower lips (or lids) differently interpolate linearly across that sheet, so
// that when the lips part or the jaw drops the sheet stretches with the opening (a membrane
// across the open mouth, never folded), and when the lids close it shrinks to 12-15 % of its
// angle (never to zero: no degenerate triangles).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "core/sequence.h"
#include "synth/canonical_face.h"

namespace facecap {

// Which side of the face a field acts on (the face's own left is +x). Jaw sideways fields are
// named after the direction the chin moves.
enum class FaceSide { kCentre, kLeft, kRight };
std::string ToString(FaceSide side);

// A local rotation of a field: the rest position of vertex i of the field is rotated about the
// axis through axis_point_mm along `axis` (unit, right-handed) by
// weight_of_field * angle_deg * weight[i] degrees; the resulting displacement adds to the others.
// Used where tissue moves on an arc: the brows slide over the skull.
struct FieldRotation {
  Eigen::Vector3d axis_point_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  double angle_deg = 0.0;
  Eigen::VectorXf weight;  // #vertices of the field, in [0, 1]
};

// One deformation field. Its per-vertex data are sparse (`vertices`); its jaw, eyelid and lip
// roll motions act through the model's shared jaw weight, lid shares and lip roll weights.
struct ExpressionField {
  std::string name;  // "lip_corner_puller_left"
  std::string facs;  // the FACS action unit it imitates, "AU12"
  FaceSide side = FaceSide::kCentre;
  std::string region;       // "brow", "eye", "nose", "cheek", "mouth" or "jaw"
  std::string description;  // one line for people
  // Canonical vertex ids (MediaPipe numbering) the field is placed by.
  std::vector<int> anchors;

  // Vertex ids the field moves, ascending; every per-vertex array below has one row per entry.
  std::vector<int> vertices;
  // #vertices x 3 displacement in mm at weight 1; scales linearly with the weight.
  PositionsF displacement_mm;
  // #vertices offsets in mm along the rest normal at weight 1 (negative = into the face, a
  // furrow); scales with weight^2, so wrinkles appear late in a contraction. Empty: no wrinkles.
  Eigen::VectorXf wrinkle_mm;
  // Rotations whose displacements add to the linear ones (see FieldRotation).
  std::vector<FieldRotation> rotations;

  // The field's share of the jaw pose at weight 1; the jaw pose of a weight vector is the
  // weighted sum over the fields (see ExpressionModel::JawPoseOf).
  double jaw_pitch_deg = 0.0;      // opening about the hinge axis
  double jaw_yaw_deg = 0.0;        // positive: the chin moves to the face's left (+x)
  double jaw_protrusion_mm = 0.0;  // forward (+z)

  // Eyelids (eye fields of one side): at weight 1 the upper lid contour rotates down by
  // upper_lid_deg and the lower one up by lower_lid_deg (negative: the lid opens) about the
  // eyeball centre, scaled along the eye by a profile that is 1 in the middle and 0 at the corners
  // (lens-shaped, or with lid_follows_opening the opening's own angle at x over its widest);
  // the opening between the contours and the lids' skin follow (see ExpressionModel).
  double upper_lid_deg = 0.0;
  double lower_lid_deg = 0.0;
  bool lid_follows_opening = false;
  // Lip rolls (mouth fields): at weight 1 the upper / lower lip rotates by these angles about an
  // axis along it through the lip's body (positive rolls out, the inner contour moving forward
  // and away from the other lip; negative rolls in), fully in the middle of the mouth, 30 % at
  // the corners, the lip's skin following over 12 mm.
  double upper_lip_roll_deg = 0.0;
  double lower_lip_roll_deg = 0.0;

  // Measured on the rest face at weight 1: the centroid of the vertices that move more than
  // 0.01 mm and the largest distance of such a vertex from it (mm); the largest vertex
  // displacement (mm).
  Eigen::Vector3d region_center_mm = Eigen::Vector3d::Zero();
  double region_radius_mm = 0.0;
  double max_displacement_mm = 0.0;
};

// The jaw pose of a weight vector: the sums of weight * the fields' jaw shares.
struct JawPose {
  double pitch_deg = 0.0;
  double yaw_deg = 0.0;
  double protrusion_mm = 0.0;
};

struct ExpressionOptions {
  // Scales every displacement, rotation angle and jaw motion (1 = the magnitudes of
  // docs/expressions.md: jaw drop 25 mm at the chin, mouth corners 8-9 mm, brows 7-8 mm).
  double motion_scale = 1.0;
  // Scales every wrinkle depth (0 = no wrinkles; 1 = forehead lines 0.2-0.5 mm deep).
  double wrinkle_scale = 1.0;
  // The jaw hinge: the axis through both condyles, parallel to x, at this height and depth
  // (face frame, mm). On the canonical face that is about 28 mm below eye level and 80 mm
  // behind the eyes, 125 mm from the chin, near where the ears would be.
  double hinge_y_mm = -28.0;
  double hinge_z_mm = -80.0;
  // Half the distance between the condyles (mm): sideways jaw motion pivots about one of them.
  double condyle_half_width_mm = 70.0;

  // Throws InvalidInput naming the field and its bad value.
  void Check() const;
};

// The names of the fields, in the order of ExpressionModel::fields() and of timeline columns.
// Sided fields come in pairs, "<unit>_left" then "<unit>_right". Independent of any mesh.
const std::vector<std::string>& ExpressionNames();
// The column of a field name; throws InvalidInput naming the unknown field.
int ExpressionIndex(const std::string& name);
// MediaPipe's canonical face is mirror symmetric: the canonical vertex at (-x, y, z) of vertex
// `canonical_id` (itself on the mid-line). Throws InvalidInput outside [0, 468).
int CanonicalMirror(int canonical_id);

// The fields placed on one rest face, and posing.
//
// Composition (Pose): with the rest positions p (relief included) and the weights w_f,
//   1. every field adds, independently of order, w_f * displacement + w_f^2 * wrinkle * n (n the
//      smooth rest normal) + the displacement of each of its rotations applied to p;
//      the eyelids add a rotation of p about the eyeball centre: per eye, the closing angles of
//      the lid contours at the vertex's x are summed over the fields (B upper, A lower, each
//      w_f * angle * profile); where A + B exceeds 72 % of the opening's angle it saturates
//      smoothly towards 88 % (c -> 0.72 + 0.16 tanh((c - 0.72) / 0.16), both scaled alike), so
//      lids that close and squeeze at once never cross; the vertex rotates by B * upper share -
//      A * lower share (shares: 1 on the contour and the lid's skin, fading away from the eye,
//      linear in angle across the opening);
//      the lips add their rolls: the fields' roll angles summed per lip, rolling in saturating
//      (linear to 6 degrees, then smoothly towards 12), each lip rotated about its own axis;
//   2. then the jaw-weighted region is moved rigidly, per vertex by its jaw weight s in [0, 1]:
//      rotated about the hinge axis by s * pitch, then about the vertical axis through the
//      condyle on the side the chin moves to by s * yaw, then translated by s * (protrusion
//      forward + the condyles' forward glide on the articular eminence, (0, -1, 2.5) mm *
//      (pitch / 20 deg)^2). So what step 1 did to the chin and lower lip is carried by the jaw.
// The jaw weight is 1 on the chin and lower lip, 0.05 on the upper lip, 0.5 at the mouth corners,
// falls off smoothly above the mouth (0 above the nose) and, on the cheeks, across a band that
// rises from the corners towards the hinge (0 above eye level); across the mouth sheet it goes
// linearly from the upper to the lower contour, so the closing triangles stretch as the jaw opens.
// Eyelids and lips saturate as described, and never cross; other combinations are free: weights
// that drive every field to 1 at once still give an unfolded mesh, but not a face anyone makes.
class ExpressionModel {
 public:
  // From a refinement of the canonical face (RefineFace). Fields are placed on the smooth surface
  // (the relief removed along the normal), so relief does not perturb them; posed positions
  // include the relief. Throws InvalidInput for bad options, a landmark map without 468 entries
  // inside the mesh, or landmarks that do not describe an open canonical face (closed eyes).
  explicit ExpressionModel(const RefinedFace& face, const ExpressionOptions& options = {});
  // From any mesh in the face frame (mm) whose canonical landmarks are known:
  // canonical_to_vertex[i] is the vertex of canonical vertex i (468 entries; the canonical mesh
  // itself: 0..467); relief_mm (#V, or empty for none) as RefinedFace::relief_mm.
  ExpressionModel(const Mesh& rest_mm, const std::vector<int>& canonical_to_vertex,
                  const Eigen::VectorXd& relief_mm = Eigen::VectorXd(),
                  const ExpressionOptions& options = {});

  int num_fields() const { return static_cast<int>(fields_.size()); }
  int num_vertices() const { return static_cast<int>(rest_positions_.rows()); }
  const std::vector<ExpressionField>& fields() const { return fields_; }
  const ExpressionField& field(const std::string& name) const;  // throws InvalidInput
  const ExpressionOptions& options() const { return options_; }
  // The rest mesh (topology of every pose) and its #V by 3 positions in mm.
  const Mesh& rest_mesh() const { return rest_mesh_; }
  const PositionsD& rest_positions_mm() const { return rest_positions_; }
  // #V by 3 unit normals of the smooth rest surface (what wrinkles displace along).
  const PositionsD& rest_normals() const { return rest_normals_; }
  // The jaw weight: the vertices the jaw moves (ascending) and their weights in (0, 1].
  const std::vector<int>& jaw_vertices() const { return jaw_vertices_; }
  const Eigen::VectorXf& jaw_weight() const { return jaw_weight_; }
  // The vertex of a canonical landmark; throws InvalidInput outside [0, 468).
  int CanonicalVertex(int canonical_id) const;

  // Checks a weight vector: num_fields() entries, each finite and in [0, 1]; throws
  // InvalidInput naming the first bad field and value (`what` says where the vector came from).
  void CheckWeights(const std::vector<double>& weights, const std::string& what = "weights") const;
  JawPose JawPoseOf(const std::vector<double>& weights) const;
  // #V by 3 posed positions in mm (see the composition above). All weights 0 gives the rest
  // positions exactly; vertices no active field reaches keep their rest positions exactly.
  // Throws InvalidInput for bad weights.
  PositionsF Pose(const std::vector<double>& weights) const;
  // The same into `out`, reusing `displacement` (#V by 3, resized as needed) between calls.
  void Pose(const std::vector<double>& weights, PositionsF* out, PositionsD* displacement) const;
  // One field alone at `weight`.
  PositionsF PoseField(const std::string& name, double weight = 1.0) const;

 private:
  void Build(const Eigen::VectorXd& relief_mm);

  ExpressionOptions options_;
  Mesh rest_mesh_;
  std::vector<int> canonical_to_vertex_;
  PositionsD rest_positions_;
  PositionsD rest_normals_;
  std::vector<ExpressionField> fields_;
  std::vector<int> jaw_vertices_;
  Eigen::VectorXf jaw_weight_;
  // Per eye ([0] right, [1] left): the vertices the lids can move and, over them, the upper and
  // lower lid shares, the opening's angle at the vertex's x (degrees), the lens profile and the
  // opening profile (angle / widest angle).
  struct Eyelids {
    Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();
    std::vector<int> vertices;
    Eigen::VectorXf upper_share, lower_share, opening_deg, lens, opening_share;
  };
  Eyelids eyelids_[2];
  // The vertices the lip rolls move and their upper / lower lip roll weights.
  struct LipRolls {
    Eigen::Vector3d upper_axis_point_mm = Eigen::Vector3d::Zero();
    Eigen::Vector3d lower_axis_point_mm = Eigen::Vector3d::Zero();
    std::vector<int> vertices;
    Eigen::VectorXf upper, lower;
  };
  LipRolls lip_rolls_;
};

// A performance: one weight per field per frame.
struct Timeline {
  // frames x fields weights in [0, 1]; columns in ExpressionNames() order.
  std::vector<std::vector<double>> weights;
  // What it is: "range_of_motion", "speech", or a config's name.
  std::string performance;
  double frames_per_second = 30.0;

  int num_frames() const { return static_cast<int>(weights.size()); }
};
// Throws InvalidInput unless every row has ExpressionNames().size() finite weights in [0, 1] and
// frames_per_second is positive; names the frame and field.
void CheckTimeline(const Timeline& timeline);

// The named poses of the range of motion, in order: every field alone at weight 1 (in
// ExpressionNames() order), then combinations (smile + jaw, brows up + eyes closed, pucker +
// cheek puff, surprise, anger, disgust, sadness, fear, smirk, shout, jaw sideways + pucker,
// wink + smile). Each pose is a sparse list of (field, weight).
struct TimelinePose {
  std::string name;
  std::vector<std::pair<std::string, double>> weights;
};
const std::vector<TimelinePose>& RangeOfMotionPoses();

// The range of motion: each pose of RangeOfMotionPoses() in turn (or only those named in
// `poses`, in that order), ramping up from and back down to neutral (a pose spread over L frames
// has weights sin(pi (k + 1) / (L + 1)), k < L; poses share the frames as evenly as possible).
// Needs frames >= the number of poses (58 for all): throws InvalidInput naming the minimum
// otherwise, and for a pose name that is not in RangeOfMotionPoses(). 30 frames per second.
// Pace: the jaw-opening muscles' theoretical unloaded maximum velocity is 457 +- 183 mm/s
// (J Oral Rehabil 1991;18:169, Hill's equation fitted to 17 adults), and a full jaw drop moves
// the chin 25 mm: a third of a second for a large motion, L >= 10 at 30 fps. With fewer frames
// per pose the performance moves faster than a face can (SynthSummary reports its peak vertex
// speed), which frame-to-frame tracking is not built to follow.
Timeline RangeOfMotionTimeline(int frames, const std::vector<std::string>& poses = {});

// The compact range of motion, the synthetic sessions' default: the 12 combinations of
// RangeOfMotionPoses() followed by the four mouth and jaw motions none of them holds
// (lip_funneler, lip_suck, jaw_thrust, jaw_sideways_right). Every field but a few one-sided ones
// moves in it; at 10 frames per pose it takes 160 frames (5.3 s), where all 58 poses would take
// 580.
const std::vector<std::string>& CompactRangeOfMotionPoses();

// A speech-like performance for held-out evaluation, 30 frames per second: phrases of 4-10
// syllables at 3-6 syllables per second separated by pauses of 0.35-0.75 s (the jaw opens once
// per syllable: 2.5-4 times per second on average); each syllable a consonant viseme
// (closed lips, f/v, s, sh, w, ...) then a vowel (aa, eh, ee, oh, oo, er) with random stress and a
// little left/right asymmetry, smoothly interpolated (coarticulation); plus blinks every 2-5 s,
// brow raises or frowns every 1.5-4 s and an occasional smile. Deterministic in the seed.
// Throws InvalidInput for frames < 1.
Timeline SpeechLikeTimeline(int frames, uint32_t seed = 1);

// Keyframes: every field that has keyframes is interpolated linearly between them and holds its
// first/last value before/after them; fields without keyframes are 0.
struct ExpressionKeyframe {
  int frame = 0;
  std::string field;
  double weight = 0.0;
};
// Throws InvalidInput for frames < 1, an unknown field (naming it), a frame outside
// [0, frames), a weight outside [0, 1] or two keyframes of one field on one frame.
Timeline KeyframeTimeline(const std::vector<ExpressionKeyframe>& keyframes, int frames,
                          const std::string& performance = "keyframes");

// A timeline from YAML (keys map one-to-one onto the fields below; unknown keys are an error):
//   performance: take_1        # optional name; default: the builtin's name, else "keyframes"
//   frames: 120                # required, >= 1
//   frames_per_second: 30      # optional
//   builtin: speech            # optional: range_of_motion | speech | none (default none)
//   poses: compact             # optional, range_of_motion only: all (default) | compact |
//                              #   a list of pose names ([shout, anger, ...]), in order
//   seed: 1                    # optional, speech only
//   keyframes:                 # optional; each {frame, field, weight}; with a builtin, the
//     - {frame: 0, field: jaw_drop, weight: 0}    # fields named here replace its columns
//     - {frame: 30, field: jaw_drop, weight: 1}
// Throws InvalidInput naming the key, field or value that is wrong.
Timeline ParseTimeline(const std::string& yaml_text);
// The same from a file; throws IoError when it cannot be read.
Timeline LoadTimeline(const std::string& path);

// Poses every frame of the timeline (in parallel over frames). The sequence's topology is the
// rest mesh with frame 0's positions; its sample rate is the timeline's frames per second.
// Throws InvalidInput for an invalid timeline.
MeshSequence Perform(const ExpressionModel& model, const Timeline& timeline);

}  // namespace facecap
