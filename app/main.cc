// facecap: video-based facial performance capture and feature-point selection.
// A table of commands; each parses its own arguments and calls one stage.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "app/commands.h"
#include "core/error.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* summary;
};

const Command kCommands[] = {
    {"demo", facecap::RunDemoCommand,
     "render the default synthetic session into demo/session and run the whole chain on it"},
    {"capture", facecap::RunCaptureCommand,
     "check a session's videos, synchronize the cameras, calibrate the rig"},
    {"curvature", facecap::RunCurvatureCommand,
     "per-vertex curvature (H, K, k1, k2) of a PLY/OBJ mesh over adaptive N-ring patches"},
    {"evaluate", facecap::RunEvaluateCommand,
     "measure a stage's output against a synthetic session's ground truth (goal table)"},
    {"reconstruct", facecap::RunReconstructCommand,
     "from a captured session to one tracked mesh sequence (stereo, COLMAP, tracking)"},
    {"landmarks", facecap::RunLandmarksCommand,
     "inner eye corners and scale: 2D per view, triangulated onto the mesh, or from a bare mesh"},
    {"animate", facecap::RunAnimateCommand,
     "influence weights from the tracked take; every vertex from feature-point trajectories"},
    {"export", facecap::RunExportCommand,
     "export a session's sequence and feature points: C3D, PC2, glTF binary, OBJ/PLY per frame"},
    {"retarget", facecap::RunRetargetCommand,
     "carry a session's performance over to another face through its landmarks -> PLY/PC2/glb"},
    {"register", facecap::RunRegisterCommand,
     "register independently meshed frames into one topology (non-rigid ICP) -> PLY + PC2"},
    {"select", facecap::RunSelectCommand,
     "select N feature points on a mesh sequence (segments, range of motion, quotas)"},
    {"run", facecap::RunRunCommand,
     "the whole chain on a session folder, resumable, with a report (SESSION/report/)"},
    {"config", facecap::RunConfigCommand,
     "the stage sections of session.yaml: --print-defaults, --check FILE"},
    {"synth", facecap::RunSynthCommand,
     "render a synthetic capture session (videos, calibration take, exact ground truth)"},
};

void PrintUsage(FILE* out) {
  std::fprintf(out,
               "facecap: video-based facial performance capture and feature-point selection\n\n"
               "usage: facecap COMMAND [options]    (facecap COMMAND --help for its options)\n\n"
               "commands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-12s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    PrintUsage(stderr);
    return 2;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(stdout);
    return 0;
  }
  for (const auto& c : kCommands) {
    if (name == c.name) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const facecap::Error& e) {
        // A stage's message may start with its own name ("landmarks: frames must ..."): once.
        std::string message = e.what();
        if (message.rfind(name + ": ", 0) == 0) message.erase(0, name.size() + 2);
        std::fprintf(stderr, "facecap %s: error: %s\n", c.name, message.c_str());
        return 1;
      } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "facecap %s: error: out of memory\n", c.name);
        return 1;
      } catch (const std::exception& e) {
        std::fprintf(stderr, "facecap %s: internal error: %s\n", c.name, e.what());
        return 3;
      }
    }
  }
  std::fprintf(stderr, "facecap: unknown command '%s' (facecap --help lists them)\n", name.c_str());
  return 2;
}
