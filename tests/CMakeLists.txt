# Tests mirror the modules: tests/<module>/<source>_test.cc. tests/support/ holds shared
# fixtures and metrics. Slow tests carry the label "slow" and are left out of the default run
# (ctest -LE slow); run them with ctest -L slow.
include(GoogleTest)

add_library(facecap_test_support
  support/metrics.cc
  support/moving_crease.cc
  support/session_text.cc
  support/small_disk.cc
  support/temp_dir.cc
)
target_include_directories(facecap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
# Every test may use the synthetic rig (synth/) for its ground truth.
target_link_libraries(facecap_test_support PUBLIC facecap_core facecap_synth GTest::gtest)
target_compile_definitions(facecap_test_support PRIVATE FACECAP_BINARY="$<TARGET_FILE:facecap>")

# OpenCV for tests that check facecap against OpenCV (cv::projectPoints, ChArUco detection).
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d aruco videoio imgcodecs)
add_library(facecap_opencv INTERFACE)
target_link_libraries(facecap_opencv INTERFACE ${OpenCV_LIBS})
target_include_directories(facecap_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})

# facecap_add_test(NAME source.cc [LABELS l1 l2] [LIBS lib...])
function(facecap_add_test name source)
  cmake_parse_arguments(ARG "" "" "LABELS;LIBS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE facecap_test_support GTest::gtest_main ${ARG_LIBS}
    facecap_warnings)
  target_compile_definitions(${name} PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Tests of the command line (tests/app/) run the facecap binary: build it first.
  if(source MATCHES "^app/")
    add_dependencies(${name} facecap)
  endif()
  # Every ctest name carries its module: "select/LargestRemainder.ApportionsAndCaps".
  string(REGEX REPLACE "/.*" "" module "${source}")
  if(ARG_LABELS)
    gtest_discover_tests(${name} TEST_PREFIX "${module}/"
      PROPERTIES LABELS "${ARG_LABELS}" DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${name} TEST_PREFIX "${module}/" DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

facecap_add_test(curvature_test core/curvature_test.cc LIBS TBB::tbb)
facecap_add_test(mesh_io_test core/mesh_io_test.cc)
facecap_add_test(hk_classification_test select/hk_classification_test.cc LIBS facecap_select)
facecap_add_test(segmentation_test select/segmentation_test.cc LIBS facecap_select)
facecap_add_test(selection_test select/selection_test.cc LIBS facecap_select)
facecap_add_test(canonical_face_test synth/canonical_face_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(mesh_check_test core/mesh_check_test.cc)
facecap_add_test(render_test core/render_test.cc)
facecap_add_test(image_test core/image_test.cc)
facecap_add_test(range_of_motion_test select/range_of_motion_test.cc LIBS facecap_select)
facecap_add_test(sequence_test core/sequence_test.cc)
facecap_add_test(geometry_test core/geometry_test.cc)
facecap_add_test(stats_test core/stats_test.cc)
facecap_add_test(session_layout_test core/session_layout_test.cc)
facecap_add_test(landmarks_file_test core/landmarks_file_test.cc)
facecap_add_test(synthetic_surfaces_test core/synthetic_surfaces_test.cc)
facecap_add_test(curvature_cli_test app/curvature_cli_test.cc)
facecap_add_test(select_stage_test select/select_stage_test.cc LIBS facecap_select)
facecap_add_test(select_rom_greedy_test select/select_rom_greedy_test.cc
  LIBS facecap_select facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(camera_rig_test capture/camera_rig_test.cc LIBS facecap_capture facecap_synth facecap_opencv)
facecap_add_test(appearance_test synth/appearance_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(rig_renderer_test capture/rig_renderer_test.cc LIBS facecap_capture facecap_synth TBB::tbb)
facecap_add_test(charuco_board_test capture/charuco_board_test.cc LIBS facecap_capture facecap_synth facecap_opencv)
facecap_add_test(expressions_test synth/expressions_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(video_test capture/video_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(synth_session_test synth/synth_session_test.cc LIBS facecap_capture facecap_synth nlohmann_json::nlohmann_json)
find_package(dlib REQUIRED)
facecap_add_test(synth_dlib_test synth/synth_dlib_test.cc LIBS facecap_capture facecap_synth dlib::dlib)
facecap_add_test(synth_cli_test app/synth_cli_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(sync_test capture/sync_test.cc LIBS facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(capture_stage_test capture/capture_stage_test.cc LIBS facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(calibration_test capture/calibration_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(colmap_test reconstruct/colmap_test.cc LIBS facecap_reconstruct)
facecap_add_test(stereo_test reconstruct/stereo_test.cc LIBS facecap_reconstruct)
facecap_add_test(mesh_cleanup_test reconstruct/mesh_cleanup_test.cc LIBS facecap_reconstruct)
facecap_add_test(register_test reconstruct/register_test.cc LIBS facecap_reconstruct facecap_capture facecap_synth OpenMeshTools)
# The same file with FACECAP_SLOW_TESTS: the 8 k vertex, 6 frame registration (ctest -L slow).
facecap_add_test(register_slow_test reconstruct/register_test.cc LABELS slow
  LIBS facecap_reconstruct facecap_capture facecap_synth OpenMeshTools)
target_compile_definitions(register_slow_test PRIVATE FACECAP_SLOW_TESTS)
facecap_add_test(register_cli_test app/register_cli_test.cc
  LIBS facecap_reconstruct facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(tracking_test reconstruct/tracking_test.cc LIBS facecap_reconstruct facecap_capture facecap_synth)
# The same file with FACECAP_SLOW_TESTS: tracking without the anchor term and with other settings.
facecap_add_test(tracking_slow_test reconstruct/tracking_test.cc LABELS slow
  LIBS facecap_reconstruct facecap_capture facecap_synth)
target_compile_definitions(tracking_slow_test PRIVATE FACECAP_SLOW_TESTS)
facecap_add_test(mesh_landmarks_test landmarks/mesh_landmarks_test.cc LIBS facecap_landmarks facecap_capture facecap_synth)
facecap_add_test(evaluate_reconstruct_test reconstruct/evaluate_reconstruct_test.cc
  LIBS facecap_reconstruct facecap_capture facecap_synth nlohmann_json::nlohmann_json)
# JPEG photographs for the 2D detector's test are read with OpenCV's imgcodecs.
find_package(OpenCV REQUIRED COMPONENTS imgcodecs)
facecap_add_test(face_detector_test landmarks/face_detector_test.cc
  LIBS facecap_landmarks facecap_capture facecap_synth facecap_opencv opencv_imgcodecs dlib::dlib)
facecap_add_test(evaluate_cli_test app/evaluate_cli_test.cc
  LIBS facecap_reconstruct facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(reconstruct_stage_test reconstruct/reconstruct_stage_test.cc
  LIBS facecap_reconstruct facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(reconstruct_errors_test reconstruct/reconstruct_errors_test.cc
  LIBS facecap_reconstruct facecap_capture facecap_synth)
facecap_add_test(landmarks_stage_test landmarks/landmarks_stage_test.cc
  LIBS facecap_landmarks facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(landmarks_cli_test app/landmarks_cli_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(multiview_landmarks_test landmarks/multiview_landmarks_test.cc
  LIBS facecap_landmarks facecap_capture facecap_synth)
# Exporters (animate/: facecap_export). The glTF test reads the .glb back with Debian's tinygltf.
find_package(TinyGLTF REQUIRED)
facecap_add_test(c3d_test export/c3d_test.cc LIBS facecap_export)
facecap_add_test(gltf_export_test export/gltf_export_test.cc LIBS facecap_export TinyGLTF::TinyGLTF)
facecap_add_test(export_stage_test export/export_stage_test.cc LIBS facecap_export)
facecap_add_test(export_cli_test app/export_cli_test.cc)
# Blender 3.4 in background mode as the client (a few seconds; skipped without blender).
facecap_add_test(export_blender_test export/export_blender_test.cc LABELS client
  LIBS facecap_export nlohmann_json::nlohmann_json)
facecap_add_test(influence_test interpolate/influence_test.cc LIBS facecap_animate)
facecap_add_test(rbf_test interpolate/rbf_test.cc LIBS facecap_animate)
facecap_add_test(geodesic_cut_test interpolate/geodesic_cut_test.cc LIBS facecap_animate facecap_capture facecap_synth)
facecap_add_test(greedy_placement_test interpolate/greedy_placement_test.cc
  LIBS facecap_animate facecap_capture facecap_synth)
facecap_add_test(evaluate_animate_test animate/evaluate_animate_test.cc
  LIBS facecap_animate facecap_capture facecap_synth nlohmann_json::nlohmann_json)
add_dependencies(evaluate_animate_test facecap)
facecap_add_test(animate_stage_test animate/animate_stage_test.cc
  LIBS facecap_animate facecap_export facecap_capture facecap_synth nlohmann_json::nlohmann_json)
add_dependencies(animate_stage_test facecap)
facecap_add_test(run_config_test pipeline/run_config_test.cc LIBS facecap_pipeline)
facecap_add_test(pipeline_test pipeline/pipeline_test.cc LIBS facecap_pipeline)
facecap_add_test(run_cli_test app/run_cli_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(run_natural_cli_test app/run_natural_cli_test.cc
  LIBS facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(stage_options_test pipeline/stage_options_test.cc
  LIBS facecap_pipeline nlohmann_json::nlohmann_json)
# Retargeting (animate/retarget.h) and the target faces (synth/target_face.h); its CLI part
# runs the facecap binary.
facecap_add_test(retarget_test animate/retarget_test.cc
  LIBS facecap_animate facecap_capture facecap_synth facecap_reconstruct nlohmann_json::nlohmann_json)
add_dependencies(retarget_test facecap)
# who may write where, checked writes, hardened readers, locks, child processes.
facecap_add_test(output_folder_test core/output_folder_test.cc)
facecap_add_test(files_test core/files_test.cc)
# libFuzzer targets (clang only; scripts/fuzz.sh configures build-fuzz with FACECAP_FUZZ=ON).
if(FACECAP_FUZZ)
  add_subdirectory(fuzz)
endif()
facecap_add_test(output_safety_cli_test app/output_safety_cli_test.cc
  LIBS facecap_capture facecap_synth nlohmann_json::nlohmann_json)
facecap_add_test(process_test core/process_test.cc)
facecap_add_test(determinism_cli_test app/determinism_cli_test.cc LIBS facecap_capture facecap_synth)
facecap_add_test(json_file_test core/json_file_test.cc)
facecap_add_test(option_table_test core/option_table_test.cc LIBS nlohmann_json::nlohmann_json)
