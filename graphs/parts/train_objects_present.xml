<?xml version="1.0"?>
<!-- Training set from the scans as they are (train_remove_class, when set, is taken out
     first). Defines train_* (preprocess.xml) and balance. Included by train_core.xml. -->
<graph name="train_objects_present">
  <input name="train_source" type="scene" doc="training scenes: an output of the including graph"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of these training candidates, for feature_set=context_geometry_bins (train_core.xml connects it)"/>
  <var name="max_train_samples" value="6000" doc="cap on the balanced training set"/>
  <var name="train_negative_share" value="0.25" doc="negatives kept at extraction"/>
  <var name="train_remove_class" value="" doc="a class taken out of the training scans first ('': none)"/>
  <var name="train_fill_holes" value="false" doc="fill the support under the objects taken out"/>
  <!-- The preprocessing settings, passed on to preprocess.xml (see it for each one). -->
  <var name="reference" value="floor"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0"/>
  <var name="normal_radius" value="0.03"/>
  <var name="features" value="features.context_vfh"/>
  <var name="feature_set" value="context"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count"/>
  <include file="preprocess.xml" prefix="train_" pass="reference object_class object_size spacing normal_radius features feature_set geometry_columns bins_model">
    <var name="bins_fold" value="out_of_fold"/>
    <input name="source" from="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${train_remove_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <node id="balance" stage="samples.balance">
    <param name="max_samples" value="${max_train_samples}"/>
    <param name="extraction_negative_share" value="${train_negative_share}"/>
    <input port="samples" from="train_features.samples"/>
  </node>
  <output name="samples" from="balance.samples" doc="the balanced training set"/>
  <output name="candidates" from="train_candidates.candidates" doc="the training scans' candidates (the competitors are fitted on them)"/>
  <output name="geometry" from="train_geometry.geometry" doc="their geometric descriptors"/>
</graph>
