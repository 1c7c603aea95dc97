<?xml version="1.0"?>
<!-- A sweep over the classifier's parameters (the thesis compared 80 configurations of
     weights and gamma), chosen on validation scenes and tested once.

     The mOSD training pool (learn scans) is split by scene with two file patterns: the
     models are trained on learn1*.pcd (learn1, learn10-19) and ranked on learn2*.pcd
     (learn2, learn20-29), so no validation scene is ever a training scene. Every node no
     swept parameter reaches (reading, transforms, normals, features, balancing) is computed
     once and shared; training, validation prediction and validation evaluation run once
     per variant, in parallel (node ids val_*; the validation side is parts/heldout.xml, the
     same sub-graph as the test side). The kernel's selection (node "sweep") then takes the model of
     the variant with the best validation E(5%), and only that model is evaluated on the
     test scenes (test1?.pcd): the test numbers in metrics.json choose nothing.

     sweep.csv: a row per variant with its validation metrics, the selected one marked;
     manifest.json "sweep.selected": the variant, its settings and its validation E(5%).
     Other splits: - -set train_glob=... - -set val_glob=... (scene sets must not overlap). -->
<graph name="sweep" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="pool" value="${data}/mosd" doc="the training pool: split by scene into train and validation"/>
  <var name="train_glob" value="learn1*.pcd"/>
  <var name="val_glob" value="learn2*.pcd"/>
  <var name="test" value="${data}/mosd"/>
  <var name="test_glob" value="test1?.pcd"/>
  <var name="labels" value="mosd"/>
  <var name="reference" value="support"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.1"/>
  <var name="normal_radius" value="0.015"/>
  <var name="train_negative_share" value="1" doc="tabletop scans are small: keep every training pair"/>
  <var name="max_train_samples" value="3000"/>
  <node id="train_read" stage="scene.read">
    <param name="path" value="${pool}"/>
    <param name="glob" value="${train_glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <node id="val_read" stage="scene.read">
    <param name="path" value="${pool}"/>
    <param name="glob" value="${val_glob}"/>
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

  <!-- Training (per variant from balancing on: train, save_model). -->
  <include file="parts/train_core.xml" pass="reference object_class object_size normal_radius train_negative_share max_train_samples">
    <input name="train_source" from="train_read.scenes"/>
  </include>

  <!-- Validation: the same held-out sub-graph as the test side (so both are measured the
       same way), on the validation scenes, per variant. Its files are v01/validation_*. -->
  <include file="parts/heldout.xml" prefix="val_" pass="reference object_class object_size normal_radius">
    <input name="test_source" from="val_read.scenes"/>
    <input name="model_source" from="train.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <var name="files_prefix" value="validation_"/>
    <var name="title" value="validation scenes"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>

  <!-- Test: once, on the selected model (metrics.json, e_curve.*, heat maps, pictures). -->
  <include file="parts/heldout.xml" pass="reference object_class object_size normal_radius">
    <input name="test_source" from="test_read.scenes"/>
    <input name="model_source" from="sweep.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <var name="title" value="test scenes, model selected on validation"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
  <node id="save_selected" stage="model.write">
    <param name="file" value="selected_model.ctx3d"/>
    <input port="model" from="sweep.model"/>
  </node>

  <sweep objective="val_evaluate.model.E(5%)" goal="max">
    <axis param="train.C" values="1,10"/>
    <axis param="train.gamma" values="0.003,0.01,0.03"/>
    <axis param="train.weight_positive" values="1,3"/>
    <select name="model" from="train.model"/>
  </sweep>
</graph>
