<?xml version="1.0"?>
<!-- Held-out scenes, given a model: predict (predict_core.xml), then evaluate beside the
     random and height-only baselines (the prior from train_candidates) and plot the E curve.
     Include it again with a prefix and another files_prefix to evaluate a second test set
     (demo.xml does, for rooms whose objects were removed). -->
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
    <input port="train_candidates" from="train_candidates.candidates"/>
    <input port="scenes" from="test_world.scene"/>
  </node>
  <node id="plot" stage="plot.curves">
    <param name="file" value="plots/${files_prefix}e_curve"/>
    <param name="title" value="E curve: ${object_class} context, ${title}"/>
    <input port="table" from="evaluate.curves"/>
  </node>
</graph>
