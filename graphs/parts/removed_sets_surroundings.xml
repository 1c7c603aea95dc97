<?xml version="1.0"?>
<!-- removed_context.xml's two removed test sets, each answered by a model trained on the
     surroundings with the training scans' objects taken out the same way: surr_ (cut) for
     the cut set, surr_filled_ (cut and filled) for the filled one, so no sample sees an
     object. removed_training=surroundings. On real scans an object can only be cut, and
     the model can learn what marks the positives on both sides instead of context: the
     hole and shadow of the cut, or how the scans are cropped (on mOSD it learns the crop:
     docs/results.md, "Trained on the cut"). -->
<graph name="removed_sets_surroundings">
  <input name="train_source" type="scene" doc="the training scans"/>
  <input name="test_source" type="scene" doc="the test scans"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of the training candidates (for feature_set=context_geometry_bins): unused here, each set fits its own"/>
  <input name="model_source" type="model" optional="true" doc="unused here: each set trains its own model"/>
  <input name="train_candidates" type="candidates" optional="true" doc="unused here"/>
  <input name="train_geometry" type="samples" optional="true" doc="unused here"/>
  <var name="reference" value="floor"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="normal_radius" value="0.03"/>
  <var name="max_train_samples" value="6000"/>
  <var name="train_negative_share" value="0.25"/>
  <var name="removed_feature_set" value="context_geometry" doc="the two models' samples (preprocess.xml feature_set)"/>
  <include file="train_core.xml" prefix="surr_" pass="train_source reference object_class object_size normal_radius max_train_samples train_negative_share">
    <var name="train_objects" value="removed"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="model_file" value="surroundings_model.ctx3d"/>
  </include>
  <include file="train_core.xml" prefix="surr_filled_" pass="train_source reference object_class object_size normal_radius max_train_samples train_negative_share">
    <var name="train_objects" value="removed"/>
    <var name="train_fill_holes" value="true"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="model_file" value="surroundings_filled_model.ctx3d"/>
  </include>
  <include file="heldout.xml" prefix="removed_" pass="test_source reference object_class object_size normal_radius">
    <var name="remove_class" value="${object_class}"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="pictures_prefix" value="removed_"/>
    <var name="title" value="objects removed"/>
    <input name="model_source" from="surr_train.model"/>
    <input name="bins_model" from="surr_bins_fit.model"/>
    <input name="train_candidates" from="surr_train_candidates.candidates"/>
    <input name="train_geometry" from="surr_train_geometry.geometry"/>
  </include>
  <include file="heldout.xml" prefix="filled_" pass="test_source reference object_class object_size normal_radius">
    <var name="remove_class" value="${object_class}"/>
    <var name="fill_holes" value="true"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="files_prefix" value="filled_"/>
    <var name="pictures_prefix" value="filled_"/>
    <var name="title" value="objects removed, support filled"/>
    <input name="model_source" from="surr_filled_train.model"/>
    <input name="bins_model" from="surr_filled_bins_fit.model"/>
    <input name="train_candidates" from="surr_filled_train_candidates.candidates"/>
    <input name="train_geometry" from="surr_filled_train_geometry.geometry"/>
  </include>
</graph>
