<?xml version="1.0"?>
<!-- Prediction half, given scenes and a model: preprocessing (prefix test_), context
     probabilities per candidate, heat-map clouds (heatmaps/*.ply) and pictures
     (pictures/*.png). Included by predict_context.xml and evaluate_core.xml. -->
<graph name="predict_core">
  <var name="test_source" value="" doc="scenes to predict on: an output of the including graph"/>
  <var name="model_source" value="" doc="the model: an output of the including graph (train.model, load_model.model)"/>
  <var name="prior" value="training" doc="probabilities at the balanced training set's prior (training) or at the training scans' own prior (corrected: same ranking, calibrated for rare positives)"/>
  <var name="pictures_prefix" value="" doc="prefix of the heat-map and picture files (two test sets of the same scenes must not collide)"/>
  <include file="preprocess.xml" prefix="test_">
    <var name="source" value="${test_source}"/>
  </include>
  <var name="classifier" value="svm" doc="classifier family of the model: svm (svm.predict) or gbt (gbt.predict)"/>
  <node id="predict" stage="${classifier}.predict">
    <param name="object_class" value="${object_class}"/>
    <param name="prior" value="${prior}"/>
    <input port="model" from="${model_source}"/>
    <input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/>
  </node>
  <node id="heatmaps" stage="write.heatmap">
    <param name="file" value="heatmaps/${pictures_prefix}{scene}.ply"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="scene" from="test_remove.scene"/>
  </node>
  <node id="pictures" stage="render.heatmap">
    <param name="file" value="pictures/${pictures_prefix}{scene}_{view}.png"/>
    <input port="scene" from="test_remove.scene"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
  </node>
</graph>
