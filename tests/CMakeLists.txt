# Test plugins are never installed. A discovered test whose name ctest cut (a ";" in it)
# runs no test case: FAIL_REGULAR_EXPRESSION "No tests ran" makes that a failure.
set(CTX3D_INSTALL_PLUGINS OFF)
find_package(Catch2 2 REQUIRED)
include(Catch)

# Test-only plugins, each in its own folder so the bad ones never reach the default path.
set(TEST_PLUGIN_DIR ${CMAKE_BINARY_DIR}/tests/plugins)
foreach(p testing typed bad_abi bad_unresolved bad_duplicate bad_fingerprint bad_spec bad_type)
  ctx3d_add_plugin(test_${p} SOURCES plugins/${p}.cpp OUTPUT_DIR ${TEST_PLUGIN_DIR}/${p})
endforeach()
# Worlds whose answer is known, for evaluate.context's competitor tests.
ctx3d_add_plugin(test_evaluation SOURCES plugins/evaluation.cpp OUTPUT_DIR ${TEST_PLUGIN_DIR}/evaluation)
add_library(ctx3d_test_bad_nomanifest MODULE plugins/bad_nomanifest.cpp)
set_target_properties(ctx3d_test_bad_nomanifest PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${TEST_PLUGIN_DIR}/bad_nomanifest)

add_executable(kernel_tests main.cpp test_kernel.cpp test_graph_errors.cpp test_run.cpp)
target_link_libraries(kernel_tests PRIVATE ctx3d_types Catch2::Catch2 nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})

# Stage tests: whole small graphs on real scans, compared with direct PCL calls.
add_executable(stage_tests main.cpp test_scene_stages.cpp test_context_vfh.cpp test_graphs.cpp test_synthesize.cpp test_pictures.cpp)
target_link_libraries(stage_tests PRIVATE ctx3d_types Catch2::Catch2 nlohmann_json::nlohmann_json ${PCL_LIBRARIES} PkgConfig::CAIRO)
target_compile_definitions(stage_tests PRIVATE CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CTX3D_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(stage_tests ctx3d ctx3d_test_testing)
catch_discover_tests(stage_tests TEST_PREFIX "stages: " PROPERTIES LABELS "stages" FAIL_REGULAR_EXPRESSION "No tests ran")
target_compile_definitions(kernel_tests PRIVATE
  CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}"
  CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  CTX3D_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
# Only the example and the test plugins: the kernel tests use no real stage, so a
# sanitizer build (scripts/tsan.sh) compiles no PCL stage.
add_dependencies(kernel_tests ctx3d_example ctx3d_test_bad_nomanifest)
foreach(p testing typed bad_abi bad_unresolved bad_duplicate bad_fingerprint bad_spec bad_type)
  add_dependencies(kernel_tests ctx3d_test_${p})
endforeach()
catch_discover_tests(kernel_tests TEST_PREFIX "kernel: " PROPERTIES LABELS "fast;kernel" FAIL_REGULAR_EXPRESSION "No tests ran")

# The command line, as a user calls it.
set(CLI $<TARGET_FILE:ctx3d>)
add_test(NAME "cli: validate demo graph" COMMAND ${CLI} validate ${CMAKE_SOURCE_DIR}/graphs/demo.xml)
# Expected failures go through expect_exit.sh: the exit status and the message must both be
# the intended ones (CTest's WILL_FAIL also passes on a crash).
set(EXPECT_EXIT ${CMAKE_CURRENT_SOURCE_DIR}/expect_exit.sh)
add_test(NAME "cli: validate rejects a bad graph" COMMAND ${EXPECT_EXIT} 1 "bad_many_errors.xml: [0-9]+ errors; nothing was run"
  ${CLI} validate ${CMAKE_CURRENT_SOURCE_DIR}/graphs/bad_many_errors.xml --plugin-path ${TEST_PLUGIN_DIR}/testing)
add_test(NAME "cli: validate reports a missing input file" COMMAND ${EXPECT_EXIT} 1
  "missing_input.xml:[0-9]+: error: node 'read' \\(stage scene.read\\): parameter 'path': '.*/tests/graphs/no_such_scene.pcd' does not exist"
  ${CLI} validate ${CMAKE_CURRENT_SOURCE_DIR}/graphs/missing_input.xml)
add_test(NAME "cli: bad graph errors name file and line" COMMAND ${CLI} validate ${CMAKE_CURRENT_SOURCE_DIR}/graphs/bad_many_errors.xml
  --plugin-path ${TEST_PLUGIN_DIR}/testing)
set_tests_properties("cli: bad graph errors name file and line" PROPERTIES
  PASS_REGULAR_EXPRESSION "bad_many_errors.xml:5: error: node 'b' \\(stage test.scale\\): unknown parameter 'facter' \\(did you mean 'factor'\\?\\)")
add_test(NAME "cli: inspect" COMMAND ${CLI} inspect example.scale)
set_tests_properties("cli: inspect" PROPERTIES PASS_REGULAR_EXPRESSION "factor : float  default 2  unit 1  range \\[-1000000, 1000000\\]")
add_test(NAME "cli: inspect unknown stage" COMMAND ${EXPECT_EXIT} 1 "unknown stage 'example.scal' \\(did you mean 'example.scale'\\?\\)"
  ${CLI} inspect example.scal)
# A part's interface: with lexical scope, what it declares is all it takes and gives (issue #18).
add_test(NAME "cli: inspect a graph part" COMMAND ${CLI} inspect ${CMAKE_SOURCE_DIR}/graphs/parts/heldout.xml)
set_tests_properties("cli: inspect a graph part" PROPERTIES PASS_REGULAR_EXPRESSION
  "variables \\(set them in <include> or with --set\\):.*inputs \\(connect them.*train_candidates : candidates.*outputs \\(what an includer may read.*probabilities = predict.probabilities")
# The resolved plan: what includes, variables and --set made of every node.
add_test(NAME "cli: validate --print" COMMAND ${CLI} validate ${CMAKE_SOURCE_DIR}/graphs/demo.xml --print --set removed_.title=x)
set_tests_properties("cli: validate --print" PROPERTIES PASS_REGULAR_EXPRESSION
  "removed_plot : plot.curves.*title = E curve: trash bin context, x.*\n  table <- removed_evaluate.curves")
# Stacking: the training and the test side read one bins model, fitted on the training geometry.
add_test(NAME "cli: validate a stacked feature set" COMMAND ${CLI} validate ${CMAKE_SOURCE_DIR}/graphs/synthetic_removed.xml --print
  --set feature_set=context_geometry_bins)
set_tests_properties("cli: validate a stacked feature set" PROPERTIES PASS_REGULAR_EXPRESSION
  "bins_fit : geometry.fit_bins.*geometry <- train_geometry.geometry.*removed_test_features : features.join_geometry.*bins <- bins_fit.model.*train_features : features.join_geometry.*bins <- bins_fit.model")
# Hard negative mining: the context model trains on the mined set, mined with a first model
# on the balanced one (parts/place_class.xml training_set=mine).
add_test(NAME "cli: validate hard negative mining in the place graph" COMMAND ${CLI} validate ${CMAKE_SOURCE_DIR}/graphs/place_classify.xml
  --print --set training_set=mine)
set_tests_properties("cli: validate hard negative mining in the place graph" PROPERTIES PASS_REGULAR_EXPRESSION
  "c1_mine : samples.hard_negatives.*model <- c1_first.model.*samples <- c1_features.samples.*training_set <- c1_balance.samples.*c1_train : svm.train.*samples <- c1_mine.samples")
add_test(NAME "cli: inspect a missing graph part" COMMAND ${EXPECT_EXIT} 1 "cannot read graph file '.*no_such_part.xml'"
  ${CLI} inspect ${CMAKE_SOURCE_DIR}/graphs/parts/no_such_part.xml)
# find_package(ctx3d) from an installed prefix, a plugin built out of tree, run by the
# installed binary (issue #18).
add_test(NAME "cli: an out-of-tree plugin builds against the installed ctx3d and runs"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${CMAKE_BINARY_DIR}/test-runs/out_of_tree)
set_tests_properties("cli: an out-of-tree plugin builds against the installed ctx3d and runs" PROPERTIES
  PASS_REGULAR_EXPRESSION "out-of-tree plugin: ok \\(sum 6.75\\)" LABELS "cli")
# A private single-node Slurm (scripts/slurm_local.sh; slurm-wlm and munge from
# scripts/setup.sh) and the demo graph on it as a 4-task shard array plus a gather job,
# against a local run (issue #17). Exit 77: no Slurm, or not root.
add_test(NAME "slurm: a private single-node cluster runs a job array and a job that depends on it"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_smoke.sh)
add_test(NAME "slurm: the demo graph as 4 shards plus a gather job equals a local run bit for bit"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_demo.sh ${CLI})
set_tests_properties("slurm: a private single-node cluster runs a job array and a job that depends on it" PROPERTIES
  SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "PASS: array" LABELS "slurm")
# Alone: it times the Slurm run against a local one (docs/scale.md).
set_tests_properties("slurm: the demo graph as 4 shards plus a gather job equals a local run bit for bit" PROPERTIES
  SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "PASS: the Slurm run equals the local run" LABELS "slurm;slow"
  RUN_SERIAL TRUE TIMEOUT 2400)
# A sweep: scene shards, then its variants shared out (--shard-by variant), then the gather.
add_test(NAME "slurm: a sweep as scene shards, variant shards and a gather job equals a local run bit for bit"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_demo.sh ${CLI} ${CMAKE_SOURCE_DIR}/graphs/sweep.xml)
set_tests_properties("slurm: a sweep as scene shards, variant shards and a gather job equals a local run bit for bit" PROPERTIES
  SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "PASS: the Slurm run equals the local run" LABELS "slurm;slow"
  RUN_SERIAL TRUE TIMEOUT 2400)
# Streaming scenes through chains changes nothing but memory (docs/architecture.md).
add_test(NAME "cli: a graph streamed in chunks and node after node gives the same result files, holding fewer values"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stream_same.sh ${CLI})
set_tests_properties("cli: a graph streamed in chunks and node after node gives the same result files, holding fewer values"
  PROPERTIES PASS_REGULAR_EXPRESSION "PASS: streamed and node-after-node runs are equal" LABELS "cli;slow")
# The same with gradient-boosted trees: gbt.predict takes the features in chunks too.
add_test(NAME "cli: gbt.predict reads its samples in chunks, with the same result files"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stream_same.sh ${CLI} ${CMAKE_SOURCE_DIR}/graphs/synthetic_removed.xml
    --set classifier=gbt --set train_rooms=4 --set test_rooms=4)
set_tests_properties("cli: gbt.predict reads its samples in chunks, with the same result files"
  PROPERTIES PASS_REGULAR_EXPRESSION "PASS: streamed and node-after-node runs are equal" LABELS "cli;slow")
add_test(NAME "cli: a stacked feature set through a whole graph: training scenes out of fold, test scenes from the fit on all"
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/stacking_run.sh ${CLI})
set_tests_properties("cli: a stacked feature set through a whole graph: training scenes out of fold, test scenes from the fit on all"
  PROPERTIES PASS_REGULAR_EXPRESSION "PASS: stacked run" LABELS "cli;slow")
add_test(NAME "cli: plugins" COMMAND ${CLI} plugins)
set_tests_properties("cli: plugins" PROPERTIES PASS_REGULAR_EXPRESSION "example.scale +example \\(1.0\\)")
add_test(NAME "cli: dot" COMMAND ${CLI} dot ${CMAKE_SOURCE_DIR}/graphs/example.xml)
set_tests_properties("cli: dot" PROPERTIES PASS_REGULAR_EXPRESSION "digraph")
add_test(NAME "cli: run example graph" COMMAND ${CLI} run ${CMAKE_SOURCE_DIR}/graphs/example.xml --out ${CMAKE_BINARY_DIR}/test-runs/example --no-cache)
set_tests_properties("cli: run example graph" PROPERTIES PASS_REGULAR_EXPRESSION "results: ")
# ctx3d annotate (ctx3d-annotate beside ctx3d): its errors come before any window opens.
add_test(NAME "cli: annotate without a scene" COMMAND ${CLI} annotate)
set_tests_properties("cli: annotate without a scene" PROPERTIES PASS_REGULAR_EXPRESSION "which scene\\?")
add_test(NAME "cli: annotate a missing scene" COMMAND ${CLI} annotate ${CMAKE_BINARY_DIR}/missing.pcd)
set_tests_properties("cli: annotate a missing scene" PROPERTIES PASS_REGULAR_EXPRESSION "ctx3d annotate: .*missing.pcd' does not exist")
add_test(NAME "cli: annotate a bad centres file" COMMAND ${CLI} annotate ${CMAKE_SOURCE_DIR}/../shared/data/mosd/test3.pcd
  --out ${CMAKE_CURRENT_SOURCE_DIR}/graphs/bad.centres.txt)
set_tests_properties("cli: annotate a bad centres file" PROPERTIES
  PASS_REGULAR_EXPRESSION "bad.centres.txt:3: expected 'x y z class radius'")
set_property(TEST "cli: validate demo graph" "cli: validate rejects a bad graph" "cli: validate reports a missing input file" "cli: bad graph errors name file and line"
  "cli: inspect" "cli: inspect unknown stage" "cli: inspect a graph part" "cli: validate --print" "cli: validate a stacked feature set" "cli: inspect a missing graph part" "cli: plugins" "cli: dot" "cli: run example graph"
  "cli: annotate without a scene" "cli: annotate a missing scene" "cli: annotate a bad centres file" PROPERTY LABELS "fast;cli")

# One executable per area added in the evidence work (removal, geometry, search) and the
# real-scan work (dataset readers, fuzzed readers, resampling, world frames), each
# with the stage tests' set-up.
foreach(area remove geometry proposals datasets fuzz resample frames place_learn)
  add_executable(${area}_tests main.cpp test_${area}.cpp)
  target_link_libraries(${area}_tests PRIVATE ctx3d_types Catch2::Catch2 nlohmann_json::nlohmann_json ${PCL_LIBRARIES} PkgConfig::CAIRO)
  target_compile_definitions(${area}_tests PRIVATE CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CTX3D_BINARY_DIR="${CMAKE_BINARY_DIR}"
    CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
  add_dependencies(${area}_tests ctx3d ctx3d_test_testing)
  catch_discover_tests(${area}_tests TEST_PREFIX "${area}: " PROPERTIES LABELS "stages" FAIL_REGULAR_EXPRESSION "No tests ran")
endforeach()

# Learning tests link LIBSVM and never PCL's libraries (see plugins/CMakeLists.txt).
# test_evaluate.cpp checks the binned model's text format against the fit itself, so the
# competitors' source (Eigen only) is compiled in.
add_executable(learning_tests main.cpp test_learning.cpp test_evaluate.cpp test_place.cpp ${CMAKE_SOURCE_DIR}/plugins/evaluate/competitors.cpp)
target_link_libraries(learning_tests PRIVATE ctx3d_types ctx3d_svm_common Catch2::Catch2 nlohmann_json::nlohmann_json)
target_compile_definitions(learning_tests PRIVATE
  CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(learning_tests ctx3d ctx3d_test_testing ctx3d_test_evaluation)
catch_discover_tests(learning_tests TEST_PREFIX "learning: " PROPERTIES LABELS "learning" FAIL_REGULAR_EXPRESSION "No tests ran")

# Gradient-boosted trees against XGBoost's own C API (oracle); no PCL libraries either.
add_executable(gbt_tests main.cpp test_gbt.cpp)
target_link_libraries(gbt_tests PRIVATE ctx3d_types ctx3d_xgboost Catch2::Catch2 nlohmann_json::nlohmann_json)
target_compile_definitions(gbt_tests PRIVATE CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CTX3D_BINARY_DIR="${CMAKE_BINARY_DIR}"
  CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(gbt_tests ctx3d ctx3d_test_testing)
catch_discover_tests(gbt_tests TEST_SPEC "~[slow]" TEST_PREFIX "gbt: " PROPERTIES LABELS "fast;gbt" FAIL_REGULAR_EXPRESSION "No tests ran")
catch_discover_tests(gbt_tests TEST_SPEC "[slow]" TEST_PREFIX "gbt: " PROPERTIES LABELS "slow;gbt" FAIL_REGULAR_EXPRESSION "No tests ran")

# Benchmarks (not tests): build/tests/bench_* ; see docs/benchmarks.md.
find_package(benchmark REQUIRED)
add_executable(bench_normals bench/bench_normals.cpp)
target_link_libraries(bench_normals PRIVATE ctx3d_types benchmark::benchmark nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
target_compile_definitions(bench_normals PRIVATE CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(bench_normals ctx3d)
add_executable(bench_features bench/bench_features.cpp)
target_link_libraries(bench_features PRIVATE ctx3d_types nlohmann_json::nlohmann_json)
target_compile_definitions(bench_features PRIVATE CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(bench_features ctx3d)
add_executable(bench_predict bench/bench_predict.cpp)
target_link_libraries(bench_predict PRIVATE ctx3d_types nlohmann_json::nlohmann_json)
target_compile_definitions(bench_predict PRIVATE CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(bench_predict ctx3d)
add_executable(bench_gbt bench/bench_gbt.cpp)
target_link_libraries(bench_gbt PRIVATE ctx3d_types ctx3d_xgboost nlohmann_json::nlohmann_json)
target_compile_definitions(bench_gbt PRIVATE CTX3D_TEST_PLUGIN_DIR="${TEST_PLUGIN_DIR}" CTX3D_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CTX3D_SHARED_DATA="${CMAKE_SOURCE_DIR}/../shared/data")
add_dependencies(bench_gbt ctx3d)

# ---- scripts/compare_results.py: scripts/results.sh's check against docs/results.json ----
# On two tiny hand-made tables (identical: exit 0; one value changed: exit 1 naming it)
# and a hand-made run folder; standard-library Python only.
find_package(Python3 REQUIRED COMPONENTS Interpreter)  # scripts/setup.sh installs python3
add_test(NAME "results: identical tables compare equal"
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/compare_results.py compare
    ${CMAKE_CURRENT_SOURCE_DIR}/results/recorded.json ${CMAKE_CURRENT_SOURCE_DIR}/results/recorded.json)
add_test(NAME "results: compare_results.py" COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_compare_results.py)
add_test(NAME "results: pool_place_runs.py" COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_pool_place_runs.py)
add_test(NAME "results: presence_auc.py" COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_presence_auc.py)
set_tests_properties("results: identical tables compare equal" "results: compare_results.py" "results: pool_place_runs.py"
  "results: presence_auc.py"
  PROPERTIES LABELS "fast;scripts")
