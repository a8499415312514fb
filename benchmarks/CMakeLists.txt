# Speed and accuracy benchmarks: plain programs that print their figures, off the default test
# run. CGAL is the accuracy/speed anchor and is used only here (header-only, with Eigen for its
# SVD), so no facecap library depends on it.
find_package(CGAL REQUIRED)
include(CGAL_Eigen3_support)

add_executable(curvature_benchmark curvature_benchmark.cc)
target_link_libraries(curvature_benchmark PRIVATE
  facecap_core TBB::tbb CGAL::CGAL CGAL::Eigen3_support Eigen3::Eigen facecap_warnings)

add_executable(select_benchmark select_benchmark.cc)
target_link_libraries(select_benchmark PRIVATE facecap_select facecap_core facecap_warnings)

# The pictures of docs/method.md (docs/img/rom_*.png) and the figures they show:
#   ninja method_figures && ./benchmarks/method_figures [OUTPUT_DIR]
# Uses the moving-crease case of tests/support, so it needs the test support library.
if(TARGET facecap_test_support)
  add_executable(method_figures method_figures.cc)
  target_compile_definitions(method_figures PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(method_figures PRIVATE
    facecap_select facecap_test_support facecap_core facecap_warnings)
endif()

# `facecap synth` on the default session (goal: <= 60 s on 2 cores).
add_executable(synth_benchmark synth_benchmark.cc)
target_compile_definitions(synth_benchmark PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(synth_benchmark PRIVATE facecap_capture facecap_synth facecap_core facecap_warnings)

# `facecap reconstruct` and its evaluation on the default session (against its goals):
#   benchmarks/reconstruct_benchmark [--session DIR] [--runs R] [--frames F]
add_executable(reconstruct_benchmark reconstruct_benchmark.cc)
target_compile_definitions(reconstruct_benchmark PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(reconstruct_benchmark PRIVATE
  facecap_reconstruct facecap_capture facecap_synth facecap_core facecap_warnings)
