<?xml version="1.0"?>
<!-- Held-out scenes, given a model: predict (predict_core.xml), then evaluate beside the
     geometric competitors (proximity, height, height_wall, geometry: fitted on the training
     candidates of train_core.xml), with paired differences, instances, success@k and
     calibration; plot the E curves and the reliability diagram. Include it again with a
     prefix, another files_prefix and remove_class to evaluate a second test set with the
     objects taken out (demo.xml and removed_context.xml do). -->
<graph name="heldout">
  <var name="test_source" value=""/>
  <var name="model_source" value="train.model"/>
  <var name="files_prefix" value="" doc="prefix of metrics.json, e_curve.csv, plots/e_curve.*"/>
  <var name="title" value="held-out scenes"/>
  <include file="predict_core.xml"/>
  <node id="evaluate" stage="evaluate.context">
    <param name="prefix" value="${files_prefix}"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <param name="object_size" value="${object_size}"/>
    <input port="train_candidates" from="train_candidates.candidates"/>
    <input port="scenes" from="test_remove.scene"/>
    <input port="geometry" from="test_geometry.geometry"/>
    <input port="train_geometry" from="train_geometry.geometry"/>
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
</graph>
