// The commands of the `facecap` executable. Each parses its arguments and calls one stage.
#pragma once

namespace facecap {

int RunAnimateCommand(int argc, char** argv);
int RunCaptureCommand(int argc, char** argv);
int RunCurvatureCommand(int argc, char** argv);
int RunDemoCommand(int argc, char** argv);
int RunLandmarksCommand(int argc, char** argv);
int RunEvaluateCommand(int argc, char** argv);
int RunExportCommand(int argc, char** argv);
int RunReconstructCommand(int argc, char** argv);
int RunRegisterCommand(int argc, char** argv);
int RunRetargetCommand(int argc, char** argv);
int RunRunCommand(int argc, char** argv);
int RunConfigCommand(int argc, char** argv);
int RunSelectCommand(int argc, char** argv);
int RunSynthCommand(int argc, char** argv);

}  // namespace facecap
