# One folder per plugin. Each builds a MODULE library ctx3d_<name>.so in build/plugins.
# common/ is a static helper library (cloud I/O, colour maps, size defaults) linked into them.
add_library(ctx3d_plugin_common STATIC common/cloud_io.cpp common/context.cpp)
target_link_libraries(ctx3d_plugin_common PUBLIC ctx3d_types ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)

# The SVM stages link LIBSVM and never PCL's component libraries: libpcl_ml (a dependency
# of pcl_segmentation) bundles its own modified LIBSVM exporting the same svm_* symbols
# with another struct layout, and a plugin linked to both may bind to PCL's copy.
add_library(ctx3d_svm_common STATIC common/svm_model.cpp common/svm_gemm_avx2.cpp)
# Only this file gets AVX2/FMA: it shares no Eigen or PCL types and is called after a
# run-time CPU check (common/svm_gemm.hpp).
set_source_files_properties(common/svm_gemm_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
target_include_directories(ctx3d_svm_common PUBLIC ${LIBSVM_INCLUDE_DIR})
target_link_libraries(ctx3d_svm_common PUBLIC ctx3d_types ${LIBSVM_LIBRARY} OpenMP::OpenMP_CXX)
set_target_properties(ctx3d_svm_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
set_target_properties(ctx3d_plugin_common PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

set(PCL_STAGE_LIBS ctx3d_plugin_common ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
ctx3d_add_plugin(example SOURCES example/example.cpp)
ctx3d_add_plugin(reader SOURCES reader/reader.cpp reader/datasets.cpp reader/mesh.cpp LIBS ${PCL_STAGE_LIBS} nlohmann_json::nlohmann_json)
ctx3d_add_plugin(transform SOURCES transform/transform.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(normals SOURCES normals/normals.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(keypoints SOURCES keypoints/keypoints.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(candidates SOURCES candidates/candidates.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(annotate SOURCES annotate/annotate.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(writers SOURCES writers/writers.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(context_vfh SOURCES context_vfh/context_vfh.cpp context_vfh/shape_avx2.cpp LIBS ${PCL_STAGE_LIBS})
# AVX2 without FMA (a fused multiply-add would round differently from PCL's baseline build);
# raw float arrays only, called after a run-time CPU check (context_vfh/shape_avx2.hpp).
set_source_files_properties(context_vfh/shape_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
ctx3d_add_plugin(context_vfh_pcl SOURCES context_vfh_pcl/context_vfh_pcl.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(balance SOURCES balance/balance.cpp)
ctx3d_add_plugin(svm_train SOURCES svm_train/svm_train.cpp LIBS ctx3d_svm_common)
ctx3d_add_plugin(svm_predict SOURCES svm_predict/svm_predict.cpp LIBS ctx3d_svm_common)
ctx3d_add_plugin(hard_negatives SOURCES hard_negatives/hard_negatives.cpp LIBS ctx3d_svm_common)
# Gradient-boosted trees (XGBoost's C API; Debian libxgboost-dev, scripts/setup.sh). Like the
# SVM stages, kernel and classifier library only: never PCL's component libraries.
find_path(XGBOOST_INCLUDE_DIR xgboost/c_api.h)
find_library(XGBOOST_LIBRARY xgboost)
if(NOT XGBOOST_INCLUDE_DIR OR NOT XGBOOST_LIBRARY)
  message(FATAL_ERROR "XGBoost not found (header xgboost/c_api.h: ${XGBOOST_INCLUDE_DIR}; library libxgboost: ${XGBOOST_LIBRARY}); "
                      "the gbt plugin needs it: apt-get install libxgboost-dev (scripts/setup.sh)")
endif()
add_library(ctx3d_xgboost INTERFACE)
target_include_directories(ctx3d_xgboost INTERFACE ${XGBOOST_INCLUDE_DIR})
target_link_libraries(ctx3d_xgboost INTERFACE ${XGBOOST_LIBRARY})
ctx3d_add_plugin(gbt SOURCES gbt/gbt.cpp gbt/xgb.cpp LIBS ctx3d_xgboost)
ctx3d_add_plugin(evaluate SOURCES evaluate/evaluate.cpp evaluate/competitors.cpp LIBS nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
ctx3d_add_plugin(place_kb SOURCES place_kb/place_kb.cpp)
ctx3d_add_plugin(place_score SOURCES place_score/place_score.cpp LIBS nlohmann_json::nlohmann_json)
ctx3d_add_plugin(place_learn SOURCES place_learn/plugin.cpp place_learn/features.cpp place_learn/train.cpp place_learn/classify.cpp LIBS nlohmann_json::nlohmann_json)
ctx3d_add_plugin(render SOURCES render/render.cpp LIBS ${PCL_STAGE_LIBS} PkgConfig::CAIRO)
ctx3d_add_plugin(plot SOURCES plot/plot.cpp LIBS PkgConfig::CAIRO)
ctx3d_add_plugin(synthesize SOURCES synthesize/synthesize.cpp synthesize/layout.cpp synthesize/export.cpp LIBS ${PCL_STAGE_LIBS} embree)
ctx3d_add_plugin(model_io SOURCES model_io/model_io.cpp)
ctx3d_add_plugin(remove_objects SOURCES remove_objects/remove_objects.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(objects SOURCES objects/objects.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(geometry SOURCES geometry/geometry.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(join_geometry SOURCES join_geometry/join_geometry.cpp evaluate/competitors.cpp)
ctx3d_add_plugin(geometry_bins SOURCES geometry_bins/geometry_bins.cpp evaluate/competitors.cpp LIBS OpenMP::OpenMP_CXX)
ctx3d_add_plugin(resample SOURCES resample/resample.cpp LIBS ${PCL_STAGE_LIBS})
ctx3d_add_plugin(proposals SOURCES proposals/proposals.cpp LIBS ${PCL_STAGE_LIBS} nlohmann_json::nlohmann_json)

# The interactive annotation tool (`ctx3d annotate SCENE` runs it): an executable beside
# ctx3d, the only target that links PCL's viewer. A function keeps its find_package local.
function(ctx3d_add_annotate_tool)
  find_package(PCL 1.13 REQUIRED COMPONENTS common io visualization)
  add_executable(ctx3d-annotate annotate/annotate_tool.cpp)
  set_target_properties(ctx3d-annotate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(ctx3d-annotate PRIVATE ctx3d_plugin_common ${PCL_LIBRARIES})
  add_dependencies(ctx3d ctx3d-annotate)
endfunction()
ctx3d_add_annotate_tool()
