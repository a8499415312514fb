# report/: the session report (report/index.html) from what the stages wrote, with
# its pictures, and the retarget report. Reads the stages' outputs; runs none of them.
add_library(facecap_report
  report.cc
  report_renders.cc
  retarget_report.cc
)
target_include_directories(facecap_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_report
  PUBLIC facecap_core
  PRIVATE facecap_capture facecap_reconstruct nlohmann_json::nlohmann_json facecap_warnings)
