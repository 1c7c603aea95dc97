<?xml version="1.0"?>
<!-- A context model for "object on the table" on real Kinect scans
     (the mOSD tabletop scenes in ../shared/data): train on 11 learn scenes, evaluate on 6
     held-out test scenes beside the random and height-only baselines, and write heat maps
     (heatmaps/*.ply), metrics.json and e_curve.csv into the run folder. -->
<graph name="tabletop" seed="1">
  <include file="evaluate_context.xml">
    <var name="train_glob" value="learn1*.pcd"/>
    <var name="test_glob" value="test1?.pcd"/>
    <var name="max_train_samples" value="4000"/>
  </include>
</graph>
