# interpolate/: dense motion from sparse points and the layouts made for it, on facecap_core
# alone: influence weights, the training-free RBF, the geodesic cut, sensor placement (DEIM) and
# rom-greedy. Below select/ (its rom-greedy strategy) and animate/.
add_library(facecap_interpolate
  geodesic_cut.cc
  greedy_placement.cc
  influence.cc
  rbf.cc
  sensor_placement.cc
)
target_include_directories(facecap_interpolate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_interpolate
  PUBLIC facecap_core
  PRIVATE TBB::tbb facecap_warnings)
