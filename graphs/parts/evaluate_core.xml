<?xml version="1.0"?>
<!-- Train on training scenes, predict on held-out scenes (split by scene, never by point),
     and evaluate beside the random and height-only baselines: metrics.json, e_curve.csv,
     plots/e_curve.svg|png, heat maps and pictures. -->
<graph name="evaluate_core">
  <input name="train_source" type="scene" doc="the training scenes"/>
  <input name="test_source" type="scene" doc="the held-out scenes"/>
  <!-- The preprocessing settings, passed on to preprocess.xml (see it for each one). -->
  <var name="reference" value="floor"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0"/>
  <var name="normal_radius" value="0.03"/>
  <var name="features" value="features.context_vfh"/>
  <var name="feature_set" value="context"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count"/>
  <var name="classifier" value="svm" doc="svm or gbt (train_core.xml)"/>
  <var name="max_train_samples" value="6000" doc="see train_core.xml"/>
  <var name="train_negative_share" value="0.25" doc="see train_core.xml"/>
  <var name="prior" value="training" doc="see predict_core.xml"/>
  <var name="enclosed" value="false" doc="held-out candidates only inside the scan's outline (preprocess.xml)"/>
  <include file="train_core.xml" pass="train_source classifier max_train_samples train_negative_share reference object_class object_size spacing normal_radius features feature_set geometry_columns"/>
  <include file="heldout.xml" pass="test_source classifier prior enclosed reference object_class object_size spacing normal_radius features feature_set geometry_columns">
    <input name="model_source" from="train.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
  <output name="model" from="train.model" doc="the trained model"/>
  <output name="train_candidates" from="train_candidates.candidates" doc="the training scans' candidates"/>
  <output name="train_geometry" from="train_geometry.geometry"/>
  <output name="bins_model" from="bins_fit.model" doc="geometry.fit_bins of the training candidates (for feature_set=context_geometry_bins)"/>
</graph>
