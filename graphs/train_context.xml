<?xml version="1.0"?>
<!-- Train a context model and write it to model.ctx3d in the run folder.
     ctx3d run graphs/train_context.xml --set scenes=DIR_OR_LIST --set object_class="trash bin"
     --set object_size=0.3; then predict with predict_context.xml --set model=RUN/model.ctx3d -->
<graph name="train_context" seed="1">
  <var name="scenes" value="" doc="training scenes: a folder, a .pcd/.ply file or a scene list"/>
  <var name="glob" value="*.pcd"/>
  <var name="labels" value="auto"/>
  <var name="reference" value="floor"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0" doc="point spacing the scans are resampled to before normals and features, m (0: keep each scan as it is); the model records it, and predict_context.xml / query.xml must use the same"/>
  <node id="train_read" stage="scene.read">
    <param name="path" value="${scenes}"/>
    <param name="glob" value="${glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <node id="train_annotate" stage="scene.annotate">
    <input port="scene" from="train_read.scenes"/>
  </node>
  <include file="parts/train_core.xml" pass="reference object_class object_size spacing">
    <input name="train_source" from="train_annotate.scene"/>
  </include>
</graph>
