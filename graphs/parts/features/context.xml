<?xml version="1.0"?>
<!-- Feature set "context": the thesis's context features (VFH of the blobs around each
     candidate, with height and orientation), node "features". Included by preprocess.xml. -->
<graph name="features_context">
  <node id="features" stage="${features}">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${negative_share}"/>
    <input port="scene" from="remove.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
    <input port="keypoints" from="keypoints.keypoints"/>
  </node>
</graph>
