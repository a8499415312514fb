// The retarget part of the report (report/report.h): the source and the retargeted target side by
// side at the frame of the source's peak mouth opening (retarget/retarget.json's measure
// "mouth_opening"; frame 0 without it), each seen from the front of its face (the landmarks'
// frame: forward = the mean normal, up = from the nose tip towards the inner eye corners), CPU
// rendered (core/render.h), 2 x 480 by 480 pixels under a title.
#pragma once

#include <optional>
#include <string>

#include "core/image.h"

namespace facecap {

// The picture, or nothing when SESSION/retarget/ (target.ply, target.pc2, retarget.json) or the
// source sequence it names is missing. `caption` receives a sentence about what it shows. Throws
// IoError / InvalidInput for files that exist and cannot be read.
std::optional<Image> RetargetPicture(const std::string& session_folder, std::string* caption);

}  // namespace facecap
