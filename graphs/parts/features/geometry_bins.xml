<?xml version="1.0"?>
<!-- Feature set "geometry_bins": the candidate's geometric descriptors and geo_bins (the
     stacked binned geometry log-odds, as in context_geometry_bins) without the context
     features, on the same rows: the control that says whether a stacked model's gain over
     the binned competitor comes from the context block or from the geometry alone.
     Node "features"; included by preprocess.xml, which connects its inputs; the graph must
     give preprocess a bins_model (train_core.xml and heldout.xml do). -->
<graph name="features_geometry_bins">
  <input name="scene" type="scene" doc="the scans as preprocessed (preprocess.xml's remove.scene)"/>
  <input name="normals" type="normals"/>
  <input name="keypoints" type="keypoints"/>
  <input name="candidates" type="candidates"/>
  <input name="geometry" type="samples" doc="the candidates' geometric descriptors (features.geometry)"/>
  <input name="bins_model" type="model" doc="geometry.fit_bins of the training candidates (train_core.xml's bins_fit.model)"/>
  <var name="features" value="features.context_vfh" doc="the context-feature stage"/>
  <var name="object_size" value="0.3"/>
  <var name="negative_share" value="1"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count" doc="the descriptors the geometry sets append (unused by context)"/>
  <var name="context_blocks" value="height,orientation,vfh_shape,vfh_viewpoint" doc="the context stage's feature blocks (unused by geometry)"/>
  <var name="bins_fold" value="all" doc="all (test scenes) or out_of_fold (training scenes), as in context_geometry_bins"/>
  <node id="context" stage="${features}">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${negative_share}"/>
    <input port="scene" from="${scene}"/>
    <input port="normals" from="${normals}"/>
    <input port="candidates" from="${candidates}"/>
    <input port="keypoints" from="${keypoints}"/>
  </node>
  <node id="features" stage="features.join_geometry">
    <param name="columns" value="${geometry_columns}"/>
    <param name="keep_context" value="false"/>
    <param name="bins_fold" value="${bins_fold}"/>
    <input port="samples" from="context.samples"/>
    <input port="geometry" from="${geometry}"/>
    <input port="bins" from="${bins_model}"/>
  </node>
  <output name="samples" from="features.samples" doc="one sample per (candidate, QPoint) pair"/>
</graph>
