# libFuzzer targets for facecap's file readers (tests/fuzz/fuzz_*.cc), one per format, each with a
# committed seed corpus in corpus/<name>/ (made by make_corpus.py) and a bounded ctest run
# (label "fuzz"). Only in a clang build configured for fuzzing: scripts/fuzz.sh configures
# build-fuzz with -DFACECAP_FUZZ=ON and CMAKE_CXX_FLAGS carrying
# -fsanitize=fuzzer-no-link,address,undefined, so every facecap library is instrumented; the fuzz
# executables add -fsanitize=fuzzer (libFuzzer's main) at link time. This file only defines targets.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FACECAP_FUZZ needs clang++ (libFuzzer); configure with scripts/fuzz.sh")
endif()

# Iterations of each bounded ctest run (after the seed corpus).
set(FACECAP_FUZZ_RUNS 20000 CACHE STRING "libFuzzer -runs of each ctest fuzz test")
# Also fuzz pipeline/run_config.h's ParseRunConfig in fuzz_session_yaml: links facecap_pipeline, which
# builds every library of the project (a long build with the sanitizers).
option(FACECAP_FUZZ_PIPELINE "fuzz_session_yaml also runs ParseRunConfig (builds all libraries)" OFF)

# Leave the corpus's finding_* files (reproducers of open findings) out of the ctest runs.
option(FACECAP_FUZZ_SKIP_FINDINGS "ctest fuzz runs skip the corpus's finding_* files" OFF)

set(FACECAP_FUZZ_CORPUS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(FACECAP_FUZZ_TARGETS "")

# facecap_add_fuzzer(NAME MAX_LEN LIBS lib...): executable fuzz_NAME from fuzz_NAME.cc and the
# ctest test fuzz_NAME, which runs it on a fresh work folder plus the committed seeds (read only).
function(facecap_add_fuzzer name max_len)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} fuzz_${name}.cc)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} facecap_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  # The committed corpus is only read: new inputs go to the build tree's work folder, artifacts
  # (crash-*, timeout-*, oom-*, leak-*) to build-fuzz/artifacts/.
  add_test(NAME ${target}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:${target}>
            ${FACECAP_FUZZ_CORPUS_DIR}/${name} ${CMAKE_BINARY_DIR}/fuzz/work/${name}
            ${CMAKE_BINARY_DIR}/artifacts/${name}
            -runs=${FACECAP_FUZZ_RUNS} -seed=1 -max_len=${max_len} -rss_limit_mb=1024
            -malloc_limit_mb=1024 -timeout=10)
  set_tests_properties(${target} PROPERTIES LABELS fuzz TIMEOUT 600)
  if(FACECAP_FUZZ_SKIP_FINDINGS)
    set_tests_properties(${target} PROPERTIES ENVIRONMENT FACECAP_FUZZ_SKIP_FINDINGS=1)
  endif()
  set(FACECAP_FUZZ_TARGETS ${FACECAP_FUZZ_TARGETS} ${target} PARENT_SCOPE)
endfunction()

facecap_add_fuzzer(ply 65536 LIBS facecap_core)
facecap_add_fuzzer(obj 65536 LIBS facecap_core)
facecap_add_fuzzer(pc2 65536 LIBS facecap_core)
facecap_add_fuzzer(c3d 65536 LIBS facecap_export)
# The JSON and YAML corpora hold inputs nested 40 000 to 100 000 levels deep (80-100 KB).
facecap_add_fuzzer(landmarks_json 131072 LIBS facecap_core)
facecap_add_fuzzer(feature_points_json 65536 LIBS facecap_select)
if(FACECAP_FUZZ_PIPELINE)
  facecap_add_fuzzer(session_yaml 131072 LIBS facecap_capture facecap_pipeline)
  target_compile_definitions(fuzz_session_yaml PRIVATE FACECAP_FUZZ_RUN_CONFIG)
else()
  facecap_add_fuzzer(session_yaml 131072 LIBS facecap_capture)
endif()
facecap_add_fuzzer(rig_yaml 131072 LIBS facecap_capture)

# `cmake --build build-fuzz --target fuzzers` builds them all (and nothing else).
add_custom_target(fuzzers DEPENDS ${FACECAP_FUZZ_TARGETS})
