<?xml version="1.0"?>
<!-- Train on training scenes, predict on held-out scenes (split by scene, never by point),
     and evaluate beside the random and height-only baselines: metrics.json, e_curve.csv,
     plots/e_curve.svg|png, heat maps and pictures. -->
<graph name="evaluate_core">
  <var name="train_source" value=""/>
  <var name="test_source" value=""/>
  <include file="train_core.xml"/>
  <include file="heldout.xml">
    <var name="model_source" value="train.model"/>
  </include>
</graph>
