<?xml version="1.0"?>
<!-- Feature set "context_geometry": the context features with the candidate's geometric descriptors appended (one block per column).
     Node "features"; included by preprocess.xml, which connects its inputs. -->
<graph name="features_context_geometry">
  <input name="scene" type="scene" doc="the scans as preprocessed (preprocess.xml's remove.scene)"/>
  <input name="normals" type="normals"/>
  <input name="keypoints" type="keypoints"/>
  <input name="candidates" type="candidates"/>
  <input name="geometry" type="samples" doc="the candidates' geometric descriptors (features.geometry)"/>
  <input name="bins_model" type="model" optional="true" doc="unused here (feature_set=context_geometry_bins reads it: geometry.fit_bins of the training candidates)"/>
  <var name="features" value="features.context_vfh" doc="the context-feature stage"/>
  <var name="object_size" value="0.3"/>
  <var name="negative_share" value="1"/>
  <var name="context_blocks" value="height,orientation,vfh_shape,vfh_viewpoint" doc="the context stage's feature blocks (--set context_blocks=height,orientation,vfh_shape,vfh_viewpoint,fpfh adds the blob's mean FPFH)"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count" doc="the descriptors the geometry sets append (unused by context)"/>
  <var name="bins_fold" value="all" doc="unused here (feature_set=context_geometry_bins: which bins fit a scene gets)"/>
  <node id="context" stage="${features}">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${negative_share}"/>
    <param name="blocks" value="${context_blocks}"/>
    <input port="scene" from="${scene}"/>
    <input port="normals" from="${normals}"/>
    <input port="candidates" from="${candidates}"/>
    <input port="keypoints" from="${keypoints}"/>
  </node>
  <node id="features" stage="features.join_geometry">
    <param name="columns" value="${geometry_columns}"/>
    <param name="keep_context" value="true"/>
    <input port="samples" from="context.samples"/>
    <input port="geometry" from="${geometry}"/>
  </node>
  <output name="samples" from="features.samples" doc="one sample per (candidate, QPoint) pair"/>
</graph>
