<?xml version="1.0"?>
<!-- Held-out scenes, given a model: predict (predict_core.xml), then evaluate beside the
     geometric competitors (proximity, height, height_wall, height_support, geometry, support_band, geometry_bins, geometry_bins_extent: fitted on the training
     candidates of train_core.xml), with paired differences, instances, success@k and
     calibration; plot the E curves and the reliability diagram. Include it again with a
     prefix, another files_prefix and remove_class to evaluate a second test set with the
     objects taken out (demo.xml and removed_context.xml do). -->
<graph name="heldout">
  <input name="test_source" type="scene" doc="the held-out scenes"/>
  <input name="model_source" type="model" doc="the model to evaluate (train_core.xml's train.model)"/>
  <input name="train_candidates" type="candidates" doc="the training scans' candidates: the geometric competitors are fitted on them"/>
  <input name="train_geometry" type="samples" doc="their geometric descriptors"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of the training candidates, for feature_set=context_geometry_bins (train_core.xml's bins_model)"/>
  <var name="files_prefix" value="" doc="prefix of metrics.json, e_curve.csv, plots/e_curve.*"/>
  <var name="title" value="held-out scenes"/>
  <!-- The preprocessing settings, passed on to preprocess.xml (see it for each one). -->
  <var name="reference" value="floor"/>
  <var name="pose" value="auto" doc="scene.transform pose of the held-out scenes (estimate: fitted, walls off the axes)"/>
  <var name="footprint" value="false" doc="held-out candidates only over the scan's footprint (preprocess.xml)"/>
  <var name="enclosed" value="false" doc="held-out candidates only inside the scan's outline (preprocess.xml)"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0"/>
  <var name="normal_radius" value="0.03"/>
  <var name="features" value="features.context_vfh"/>
  <var name="feature_set" value="context"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count"/>
  <var name="negative_share" value="1"/>
  <var name="remove_class" value="" doc="class taken out of the held-out scans first ('': none)"/>
  <var name="fill_holes" value="false"/>
  <var name="classifier" value="svm" doc="classifier family of the model (svm or gbt)"/>
  <var name="prior" value="training" doc="see predict_core.xml"/>
  <var name="pictures_prefix" value="" doc="prefix of the heat-map and picture files"/>
  <include file="predict_core.xml" pass="test_source model_source bins_model reference pose footprint enclosed object_class object_size spacing normal_radius features feature_set geometry_columns negative_share remove_class fill_holes classifier prior pictures_prefix"/>
  <!-- The evaluation gathers every held-out scene's objects, not the whole scenes. -->
  <node id="test_objects" stage="scene.objects">
    <param name="classes" value="${object_class}"/>
    <input port="scene" from="test_remove.scene"/>
  </node>
  <node id="evaluate" stage="evaluate.context">
    <param name="prefix" value="${files_prefix}"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <param name="object_size" value="${object_size}"/>
    <input port="train_candidates" from="${train_candidates}"/>
    <input port="scenes" from="test_objects.objects"/>
    <input port="geometry" from="test_geometry.geometry"/>
    <input port="train_geometry" from="${train_geometry}"/>
  </node>
  <node id="plot" stage="plot.curves">
    <param name="file" value="plots/${files_prefix}e_curve"/>
    <param name="title" value="E curve: ${object_class} context, ${title}"/>
    <input port="table" from="evaluate.curves"/>
  </node>
  <node id="reliability" stage="plot.reliability">
    <param name="file" value="plots/${files_prefix}reliability"/>
    <param name="title" value="Reliability: ${object_class} context, ${title}"/>
    <input port="table" from="evaluate.reliability"/>
  </node>
  <output name="probabilities" from="predict.probabilities"/>
  <output name="candidates" from="test_candidates.candidates"/>
  <output name="scene" from="test_remove.scene"/>
</graph>
