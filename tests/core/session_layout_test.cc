// The session folder's layout (core/session_layout.h): the paths every stage and the report use.
#include "core/session_layout.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace facecap {
namespace {

TEST(SessionLayout, FilesSitInTheirStagesFolders) {
  EXPECT_EQ(RelativePath(SessionFile::kRig), "capture/rig.yaml");
  EXPECT_EQ(RelativePath(SessionFile::kSequence), "reconstruct/sequence.ply");
  EXPECT_EQ(RelativePath(SessionFile::kEvaluateAnimateReport),
            "evaluation/animate/evaluation.json");
  EXPECT_EQ(RelativePath(SessionFile::kSessionYaml), "session.yaml");
  EXPECT_EQ(SessionPath("/data/s1", SessionFile::kFeaturePoints),
            "/data/s1/select/feature_points.json");
  EXPECT_EQ(SessionPath("/data/s1", SessionFolder::kSession), "/data/s1");
  EXPECT_EQ(SessionPath("s", SessionFolder::kCalibrationVideos), "s/videos/calibration");
  EXPECT_EQ(std::string(FileName(SessionFile::kLandmarksReport)), "report.json");
  EXPECT_EQ(FolderOf(SessionFile::kLandmarksReport), SessionFolder::kLandmarks);
  EXPECT_EQ(RelativePath(SessionFile::kTargetFace), "targets/face.ply");
  EXPECT_EQ(RelativePath(SessionFile::kTargetFaceLandmarks), "targets/landmarks.json");
}

TEST(SessionLayout, EveryFileHasItsOwnPath) {
  std::set<std::string> paths;
  const int files = static_cast<int>(SessionFile::kReportPage) + 1;
  for (int i = 0; i < files; ++i) {
    const SessionFile file = static_cast<SessionFile>(i);
    const std::string path = RelativePath(file);
    EXPECT_TRUE(paths.insert(path).second) << path << " named twice";
    const std::string folder = RelativePath(FolderOf(file));
    EXPECT_EQ(path, folder.empty() ? FileName(file) : folder + "/" + FileName(file));
  }
  EXPECT_EQ(paths.size(), static_cast<size_t>(files));
}

}  // namespace
}  // namespace facecap
