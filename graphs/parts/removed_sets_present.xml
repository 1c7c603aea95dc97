<?xml version="1.0"?>
<!-- removed_context.xml's two removed test sets (objects cut; cut and filled), answered by
     the model trained on the scans as they are (train_core.xml's train.model), with the
     competitors fitted on its training candidates. removed_training=present. -->
<graph name="removed_sets_present">
  <input name="train_source" type="scene" doc="the training scans (unused here: the model is given)"/>
  <input name="test_source" type="scene" doc="the test scans"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of the training candidates (for feature_set=context_geometry_bins)"/>
  <input name="model_source" type="model" doc="the model trained on the scans as they are"/>
  <input name="train_candidates" type="candidates" doc="its training candidates"/>
  <input name="train_geometry" type="samples" doc="their geometric descriptors"/>
  <var name="reference" value="floor"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="normal_radius" value="0.03"/>
  <var name="max_train_samples" value="6000"/>
  <var name="train_negative_share" value="0.25"/>
  <var name="removed_feature_set" value="context" doc="unused here: the given model's feature set (context) is used"/>
  <include file="heldout.xml" prefix="removed_" pass="test_source model_source bins_model train_candidates train_geometry reference object_class object_size normal_radius">
    <var name="remove_class" value="${object_class}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="pictures_prefix" value="removed_"/>
    <var name="title" value="objects removed"/>
  </include>
  <include file="heldout.xml" prefix="filled_" pass="test_source model_source bins_model train_candidates train_geometry reference object_class object_size normal_radius">
    <var name="remove_class" value="${object_class}"/>
    <var name="fill_holes" value="true"/>
    <var name="files_prefix" value="filled_"/>
    <var name="pictures_prefix" value="filled_"/>
    <var name="title" value="objects removed, support filled"/>
  </include>
</graph>
