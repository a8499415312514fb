#include "report/retarget_report.h"

#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/json_file.h"
#include "core/render.h"
#include "core/sequence.h"
#include "core/session_layout.h"

namespace facecap {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr int kSize = 480;
constexpr int kTitle = 40;

// `sequence`'s frame rendered from the front of the face whose landmarks (frame 0 positions)
// `landmarks` holds ("source_position" or "target_position" of retarget.json's correspondences).
Image RenderFront(const MeshSequence& sequence, int frame, const json& correspondences,
                  const std::string& key) {
  Eigen::Vector3d en[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d nose = Eigen::Vector3d::Zero();
  for (const json& c : correspondences) {
    const std::string name = c.at("name");
    const std::vector<double> p = c.at(key).get<std::vector<double>>();
    const Eigen::Vector3d x(p.at(0), p.at(1), p.at(2));
    if (name == "endocanthion_left") en[0] = x;
    if (name == "endocanthion_right") en[1] = x;
    if (name == "pronasale") nose = x;
  }
  const Triangles triangles = MeshTriangles(sequence.topology());
  const PositionsD rest = sequence.Frame(0).cast<double>();
  const PositionsD normals = VertexNormals(triangles, rest);
  const Eigen::VectorXd areas = VertexAreas(triangles, rest);
  Eigen::Vector3d forward = (normals.transpose() * areas).normalized();
  Eigen::Vector3d up = 0.5 * (en[0] + en[1]) - nose;
  up -= up.dot(forward) * forward;
  RenderOptions o;
  o.width = kSize;
  o.height = kSize;
  o.view_direction = -forward;
  if (up.norm() > 1e-9) o.up = up.normalized();
  const PositionsD x = sequence.Frame(frame).cast<double>();
  return RenderMesh(triangles, x, {}, o);
}

}  // namespace

std::optional<Image> RetargetPicture(const std::string& session, std::string* caption) {
  const std::string dir = SessionPath(session, SessionFolder::kRetarget);
  for (const char* f : {FileName(SessionFile::kTargetMesh), FileName(SessionFile::kTargetCache),
                        FileName(SessionFile::kRetargetReport)}) {
    if (!fs::exists(dir + "/" + f)) return std::nullopt;
  }
  const json j = ReadJsonFile(SessionPath(session, SessionFile::kRetargetReport), "");
  const std::string sequence = j.at("source").at("sequence");
  const std::string cache = j.at("source").value("cache", std::string());
  if (!fs::exists(sequence) || (!cache.empty() && !fs::exists(cache))) return std::nullopt;
  int frame = 0;
  double source_change = 0, target_change = 0;
  for (const json& m : j.value("measures", json::array())) {
    if (m.value("name", "") == "mouth_opening") {
      frame = m.value("source_peak_frame", 0);
      source_change = m.value("source_change", 0.0);
      target_change = m.value("target_change", 0.0);
    }
  }
  const MeshSequence source = LoadSequence(sequence, cache);
  const MeshSequence target = LoadSequence(dir + "/" + FileName(SessionFile::kTargetMesh),
                                           dir + "/" + FileName(SessionFile::kTargetCache));
  frame = std::clamp(frame, 0, std::min(source.num_frames(), target.num_frames()) - 1);
  const json& correspondences = j.at("landmark_correspondences");
  const Image a = RenderFront(source, frame, correspondences, "source_position");
  const Image b = RenderFront(target, frame, correspondences, "target_position");
  Image out(2 * kSize, kSize + kTitle, {255, 255, 255});
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      out.Set(x, y + kTitle, a.At(x, y));
      out.Set(x + kSize, y + kTitle, b.At(x, y));
    }
  }
  const Rgb ink = {20, 20, 20};
  DrawText(out, 10, 8, "source, frame " + std::to_string(frame), ink, 2);
  DrawText(out, kSize + 10, 8, "retargeted target, frame " + std::to_string(frame), ink, 2);
  *caption = "The source (left) and the retargeted target (right) at frame " +
             std::to_string(frame) +
             ", the source's peak mouth opening (labiale superius to "
             "inferius: " +
             FormatNumber(std::round(source_change * 100) / 100) +
             " mm on the "
             "source, " +
             FormatNumber(std::round(target_change * 100) / 100) + " on the target)";
  return out;
}

}  // namespace facecap
