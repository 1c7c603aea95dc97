<?xml version="1.0"?>
<!-- Feature set "context_geometry": the context features with the candidate's geometric descriptors appended (one block per column).
     Node "features"; included by preprocess.xml. -->
<graph name="features_context_geometry">
  <node id="context" stage="${features}">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${negative_share}"/>
    <input port="scene" from="remove.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
    <input port="keypoints" from="keypoints.keypoints"/>
  </node>
  <node id="features" stage="features.join_geometry">
    <param name="columns" value="${geometry_columns}"/>
    <param name="keep_context" value="true"/>
    <input port="samples" from="context.samples"/>
    <input port="geometry" from="geometry.geometry"/>
  </node>
</graph>
