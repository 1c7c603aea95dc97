<?xml version="1.0"?>
<!-- Where should I look first? One scan and a model from train_context.xml: the K best
     distinct places for the object (proposals/<scene>.json, with the surface each stands
     on), heat-map clouds (heatmaps/<scene>.ply) and pictures with the proposals numbered
     (pictures/<scene>_{top,perspective}.png). What `ctx3d query` runs:
     ctx3d query SCAN.pcd --model RUN/model.ctx3d [--top K] [--object-class C] [--object-size D]
     object_size, object_class and reference must be those the model was trained with
     (svm.predict checks the feature layout). The scene the stages see is the preprocessing's
     (test_remove: --set remove_class=C takes C's objects out; they are outlined as removed). -->
<graph name="query" seed="1">
  <var name="scene" value="" doc="one scan: a .pcd/.ply file (or a scene list)"/>
  <var name="labels" value="auto"/>
  <var name="model" value="" doc="a model file written by train_context.xml (model.ctx3d)"/>
  <var name="top" value="10" doc="K: how many places to propose"/>
  <var name="reference" value="floor" doc="floor (rooms) or support (tabletop scans)"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0" doc="point spacing, m (0: keep); must be the one the model was trained with (svm.predict refuses another)"/>
  <node id="test_read" stage="scene.read">
    <param name="path" value="${scene}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <include file="parts/preprocess.xml" prefix="test_" pass="reference object_class object_size spacing">
    <input name="source" from="test_read.scenes"/>
  </include>
  <node id="load_model" stage="model.read">
    <param name="path" value="${model}"/>
  </node>
  <node id="predict" stage="svm.predict">
    <param name="object_class" value="${object_class}"/>
    <input port="model" from="load_model.model"/>
    <input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/>
  </node>
  <node id="proposals" stage="search.proposals">
    <param name="top" value="${top}"/>
    <param name="object_size" value="${object_size}"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="scene" from="test_remove.scene"/>
  </node>
  <node id="pictures" stage="render.heatmap">
    <input port="scene" from="test_remove.scene"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="proposals" from="proposals.proposals"/>
  </node>
  <node id="heatmaps" stage="write.heatmap">
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="scene" from="test_remove.scene"/>
  </node>
</graph>
