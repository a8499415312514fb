// A tiny session for the exporter tests: a 6 x 5 vertex sheet in millimetres that bulges over a
// few frames, written as SESSION/reconstruct/sequence.{ply,pc2} with a PC2 start frame, three
// feature points in SESSION/select/feature_points.json (one a landmark) and a session.yaml
// with the frame rate.
#pragma once

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/mesh.h"
#include "core/mesh_io.h"
#include "core/sequence.h"

namespace facecap::testing {

inline MeshSequence MakeBulgingSheet(int columns = 6, int rows = 5, int frames = 5) {
  PositionsD p(columns * rows, 3);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      p.row(r * columns + c) << 10.0 * c - 25.0, 8.0 * r - 16.0, 600.0 + 0.5 * c;
    }
  }
  Triangles t((columns - 1) * (rows - 1) * 2, 3);
  int k = 0;
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + 1 < columns; ++c) {
      const int a = r * columns + c;
      t.row(k++) << a, a + 1, a + columns + 1;
      t.row(k++) << a, a + columns + 1, a + columns;
    }
  }
  MeshSequence sequence(MakeMesh(p, t));
  for (int f = 1; f < frames; ++f) {
    PositionsF x = sequence.Frame(0);
    for (int v = 0; v < x.rows(); ++v) {
      // Vertex 0 never moves (a corner held still): some targets stay sparse-friendly.
      if (v == 0) continue;
      x(v, 2) += static_cast<float>(1.5 * f * std::sin(0.7 * v) + 0.01 * v);
      x(v, 0) += static_cast<float>(0.25 * f);
    }
    sequence.AddFrame(x);
  }
  return sequence;
}

// Writes the tiny session into `folder` (created); returns the sequence.
inline MeshSequence WriteTinySession(const std::string& folder, double fps = 25.0,
                                     float start_frame = 4.0f) {
  namespace fs = std::filesystem;
  fs::create_directories(folder + "/reconstruct");
  fs::create_directories(folder + "/select");
  MeshSequence sequence = MakeBulgingSheet();
  sequence.set_sample_rate(30.0f);  // the PC2's rate; session.yaml says otherwise
  WriteMesh(folder + "/reconstruct/sequence.ply", sequence.FrameMesh(0));
  WriteSequencePc2(folder + "/reconstruct/sequence.pc2", sequence, start_frame);
  nlohmann::json doc;
  doc["requested"] = 3;
  doc["strategy"] = "paper";
  doc["mm_per_unit"] = 1.0;
  doc["points"] = nlohmann::json::array();
  const int vertices[3] = {14, 3, 27};
  const char* roles[3] = {"landmark", "edge", "farthest"};
  for (int i = 0; i < 3; ++i) {
    const auto x = sequence.Frame(0).row(vertices[i]);
    nlohmann::json e = {{"vertex", vertices[i]},
                        {"role", roles[i]},
                        {"segment", i},
                        {"position", {x(0), x(1), x(2)}}};
    if (i == 0) e["name"] = "pronasale";
    doc["points"].push_back(e);
  }
  std::ofstream(folder + "/select/feature_points.json") << doc.dump(1);
  std::ofstream(folder + "/session.yaml")
      << "session:\n  name: tiny\n  frames_per_second: " << fps << "\n";
  return sequence;
}

}  // namespace facecap::testing
