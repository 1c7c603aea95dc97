<?xml version="1.0"?>
<!-- Feature set "context_geometry_bins": context_geometry plus geo_bins, the log-odds of the
     binned geometry model (evaluate.context's geometry_bins_extent competitor) fitted by
     geometry.fit_bins on the training candidates: out of fold for a training scene (the fit
     without it), the fit on every training scene for a test scene. So the classifier learns
     how to weigh the best geometric competitor against the context features (stacking).
     Node "features"; included by preprocess.xml, which connects its inputs; the graph must
     give preprocess a bins_model (train_core.xml and heldout.xml do). -->
<graph name="features_context_geometry_bins">
  <input name="scene" type="scene" doc="the scans as preprocessed (preprocess.xml's remove.scene)"/>
  <input name="normals" type="normals"/>
  <input name="keypoints" type="keypoints"/>
  <input name="candidates" type="candidates"/>
  <input name="geometry" type="samples" doc="the candidates' geometric descriptors (features.geometry)"/>
  <input name="bins_model" type="model" doc="geometry.fit_bins of the training candidates (train_core.xml's bins_fit.model)"/>
  <var name="features" value="features.context_vfh" doc="the context-feature stage"/>
  <var name="object_size" value="0.3"/>
  <var name="negative_share" value="1"/>
  <var name="context_blocks" value="height,orientation,vfh_shape,vfh_viewpoint" doc="the context stage's feature blocks (--set context_blocks=height,orientation,vfh_shape,vfh_viewpoint,fpfh adds the blob's mean FPFH)"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count" doc="the descriptors the geometry sets append (unused by context)"/>
  <var name="bins_fold" value="all" doc="all (test scenes: the bins fit on every training scene) or out_of_fold (training scenes: the fit without the scene); preprocess.xml passes it, the training parts set out_of_fold"/>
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
    <param name="bins_fold" value="${bins_fold}"/>
    <input port="samples" from="context.samples"/>
    <input port="geometry" from="${geometry}"/>
    <input port="bins" from="${bins_model}"/>
  </node>
  <output name="samples" from="features.samples" doc="one sample per (candidate, QPoint) pair"/>
</graph>
