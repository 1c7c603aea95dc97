<?xml version="1.0"?>
<!-- Predict an object's context on scenes with a model from train_context.xml: heat-map
     clouds (heatmaps/*.ply, for pcl_viewer or CloudCompare) and pictures (pictures/*.png).
     ctx3d run graphs/predict_context.xml --set scenes=... --set model=runs/train_context/model.ctx3d
     object_size must be the one the model was trained with (the feature layout is checked). -->
<graph name="predict_context" seed="1">
  <var name="scenes" value="" doc="scenes: a folder, a .pcd/.ply file or a scene list"/>
  <var name="glob" value="*.pcd"/>
  <var name="labels" value="auto"/>
  <var name="model" value="" doc="a model file written by train_context.xml (model.ctx3d)"/>
  <var name="reference" value="floor"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0" doc="point spacing, m (0: keep); must be the one the model was trained with (svm.predict refuses another)"/>
  <node id="test_read" stage="scene.read">
    <param name="path" value="${scenes}"/>
    <param name="glob" value="${glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <node id="load_model" stage="model.read">
    <param name="path" value="${model}"/>
  </node>
  <include file="parts/predict_core.xml" pass="reference object_class object_size spacing">
    <input name="test_source" from="test_read.scenes"/>
    <input name="model_source" from="load_model.model"/>
  </include>
</graph>
