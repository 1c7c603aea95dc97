<?xml version="1.0"?>
<!-- Prediction half, given scenes and a model: preprocessing (prefix test_), context
     probabilities per candidate, heat-map clouds (heatmaps/*.ply) and pictures
     (pictures/*.png). Included by predict_context.xml and evaluate_core.xml. -->
<graph name="predict_core">
  <input name="test_source" type="scene" doc="scenes to predict on: an output of the including graph"/>
  <input name="model_source" type="model" doc="the model: an output of the including graph (train.model, load_model.model)"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of the training candidates, for feature_set=context_geometry_bins (train_core.xml's bins_model)"/>
  <var name="prior" value="training" doc="probabilities at the balanced training set's prior (training) or at the training scans' own prior (corrected: same ranking, calibrated for rare positives)"/>
  <var name="pictures_prefix" value="" doc="prefix of the heat-map and picture files (two test sets of the same scenes must not collide)"/>
  <!-- The preprocessing settings, passed on to preprocess.xml (see it for each one). -->
  <var name="reference" value="floor"/>
  <var name="pose" value="auto" doc="scene.transform pose of the test scenes (preprocess.xml)"/>
  <var name="footprint" value="false" doc="test candidates only over the scan's footprint (preprocess.xml)"/>
  <var name="enclosed" value="false" doc="test candidates only inside the scan's outline (preprocess.xml)"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0"/>
  <var name="normal_radius" value="0.03"/>
  <var name="features" value="features.context_vfh"/>
  <var name="feature_set" value="context"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count"/>
  <var name="negative_share" value="1" doc="share of labelled-negative pairs kept at extraction"/>
  <var name="remove_class" value="" doc="class taken out of the test scans first ('': none)"/>
  <var name="fill_holes" value="false" doc="fill the support under the objects taken out"/>
  <include file="preprocess.xml" prefix="test_" pass="bins_model reference pose footprint enclosed object_class object_size spacing normal_radius features feature_set geometry_columns negative_share remove_class fill_holes">
    <input name="source" from="${test_source}"/>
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
  <output name="probabilities" from="predict.probabilities" doc="one probability per candidate"/>
  <output name="candidates" from="test_candidates.candidates"/>
  <output name="scene" from="test_remove.scene" doc="the scans as predicted on"/>
  <output name="geometry" from="test_geometry.geometry" doc="the candidates' geometric descriptors"/>
</graph>
