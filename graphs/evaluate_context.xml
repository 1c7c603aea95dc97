<?xml version="1.0"?>
<!-- Train a context model on the training scenes, evaluate it on held-out scenes (split by
     scene, never by point). Defaults: the mOSD tabletop scans, class "object on the table".
     Any list of scenes works: --set train=... --set test=... --set object_class=...
     --set object_size=... (a folder with train_glob/test_glob, a .pcd/.ply, or a scene list). -->
<graph name="evaluate_context" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train" value="${data}/mosd"/>
  <var name="train_glob" value="learn*.pcd"/>
  <var name="test" value="${data}/mosd"/>
  <var name="test_glob" value="test*.pcd"/>
  <var name="labels" value="mosd"/>
  <var name="reference" value="support"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.1"/>
  <var name="spacing" value="0" doc="point spacing both sides are resampled to, m (0: keep: the mOSD scans are all about 1.4 mm apart); e.g. 0.005 for tabletop scans of several sensors, 0.02 for rooms"/>
  <var name="normal_radius" value="0.015"/>
  <var name="train_negative_share" value="1" doc="tabletop scans are small: keep every training pair"/>
  <var name="max_train_samples" value="6000" doc="cap on the balanced training set"/>
  <node id="train_read" stage="scene.read">
    <param name="path" value="${train}"/>
    <param name="glob" value="${train_glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <node id="test_read" stage="scene.read">
    <param name="path" value="${test}"/>
    <param name="glob" value="${test_glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <include file="parts/evaluate_core.xml" pass="reference object_class object_size spacing normal_radius train_negative_share max_train_samples">
    <input name="train_source" from="train_read.scenes"/>
    <input name="test_source" from="test_read.scenes"/>
  </include>
</graph>
