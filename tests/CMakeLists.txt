# Tests mirror the modules: tests/<module>/<source>_test.cc. tests/support/ holds shared
# fixtures and metrics. Slow tests carry the label "slow" and are left out of the default run
# (ctest -LE slow); run them with ctest -L slow.
include(GoogleTest)

add_library(facecap_test_support
  support/metrics.cc
  support/temp_dir.cc
)
target_include_directories(facecap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(facecap_test_support PUBLIC facecap_core GTest::gtest)
target_compile_definitions(facecap_test_support PRIVATE FACECAP_BINARY="$<TARGET_FILE:facecap>")

# facecap_add_test(NAME source.cc [LABELS l1 l2] [LIBS lib...])
function(facecap_add_test name source)
  cmake_parse_arguments(ARG "" "" "LABELS;LIBS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE facecap_test_support GTest::gtest_main ${ARG_LIBS}
    facecap_warnings)
  target_compile_definitions(${name} PRIVATE FACECAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} facecap)
  if(ARG_LABELS)
    gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

facecap_add_test(curvature_test core/curvature_test.cc LIBS TBB::tbb)
