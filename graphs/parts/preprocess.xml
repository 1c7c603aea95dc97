<?xml version="1.0"?>
<!-- Shared preprocessing: bring scenes to the world frame, resample them to one point
     spacing (spacing: the same density for every sensor), optionally take a class's
     objects out (remove_class: the context stays, the object is gone; candidates near the
     removed points stay positive), normals, QPoints, labelled candidates and context
     features. Included by
     the training and test graphs with a prefix (train_, test_), so both sides are computed
     the same way. The scenes come from the including graph through the input `source` (a scene.read of
     real scans, or a scene.synthesize). -->
<graph name="preprocess">
  <input name="source" type="scene" doc="the scenes: an output of the including graph, e.g. train_read.scenes"/>
  <input name="bins_model" type="model" optional="true" doc="geometry.fit_bins of the training candidates, for feature_set=context_geometry_bins (train_core.xml's bins_fit.model)"/>
  <var name="bins_fold" value="all" doc="with feature_set=context_geometry_bins: all (held-out scenes) or out_of_fold (training scenes; the training parts set it)"/>
  <var name="reference" value="floor" doc="floor (rooms) or support (tabletop scans)"/>
  <var name="footprint" value="false" doc="candidates only over the scan's footprint (scene.candidates footprint): no cells outside the walls of a room off the axes"/>
  <var name="enclosed" value="false" doc="candidates only inside the scan's outline (scene.candidates enclosed): not even the band outside the walls that footprint keeps"/>
  <var name="pose" value="auto" doc="scene.transform pose: auto, or estimate (the frame fitted to the floor, its heading the sensor's: walls off the axes), viewpoint, file, none"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0" doc="voxel-grid resampling to this point spacing before normals and features, m (0: keep each scan's own density); training and test scenes must use the same (svm.predict refuses a model trained otherwise)"/>
  <var name="normal_radius" value="0.03" doc="normal neighbourhood radius, m (0: 1.5 x spacing, at least 0.01)"/>
  <var name="features" value="features.context_vfh" doc="the context-feature stage (features.context_vfh or the PCL reference features.context_vfh_pcl)"/>
  <var name="feature_set" value="context" doc="what a sample holds: context (the VFH context features), context_geometry (plus the candidate's geometric descriptors), geometry (the descriptors alone); a part in parts/features/"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count" doc="the geometric descriptors the geometry feature sets use"/>
  <var name="negative_share" value="1" doc="share of labelled-negative pairs kept at extraction (training: fewer)"/>
  <var name="remove_class" value="" doc="class whose objects are taken out of the scans before anything looks at them ('': none)"/>
  <var name="fill_holes" value="false" doc="fill the support surface under each removed object"/>
  <var name="fill_jitter" value="false" doc="with fill_holes: jitter the fill like the surface around it (cell position, the support's spread), so the patch is not a noise-free grid"/>
  <node id="world" stage="scene.transform">
    <param name="reference" value="${reference}"/>
    <param name="pose" value="${pose}"/>
    <input port="scene" from="${source}"/>
  </node>
  <node id="resample" stage="scene.resample">
    <param name="spacing" value="${spacing}"/>
    <input port="scene" from="world.scene"/>
  </node>
  <node id="remove" stage="scene.remove_objects">
    <param name="object_class" value="${remove_class}"/>
    <param name="fill" value="${fill_holes}"/>
    <param name="fill_jitter" value="${fill_jitter}"/>
    <input port="scene" from="resample.scene"/>
  </node>
  <node id="normals" stage="scene.normals">
    <param name="radius" value="${normal_radius}"/>
    <input port="scene" from="remove.scene"/>
  </node>
  <node id="keypoints" stage="scene.keypoints">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="remove.scene"/>
  </node>
  <node id="candidates" stage="scene.candidates">
    <param name="object_size" value="${object_size}"/>
    <param name="object_class" value="${object_class}"/>
    <param name="footprint" value="${footprint}"/>
    <param name="enclosed" value="${enclosed}"/>
    <input port="scene" from="remove.scene"/>
  </node>
  <!-- The candidates' geometric descriptors: the evaluator's competitors are fitted on
       them, and the geometry feature sets append them to the samples. Only where one of
       them reads it (a prediction-only graph with the VFH features skips it). -->
  <node id="geometry" stage="features.geometry" run="if-used">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="remove.scene"/>
    <input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/>
  </node>
  <!-- The samples (node "features"): one part per feature set in parts/features/. -->
  <include file="features/${feature_set}.xml" pass="features object_size negative_share geometry_columns bins_model bins_fold">
    <input name="scene" from="remove.scene"/>
    <input name="normals" from="normals.normals"/>
    <input name="keypoints" from="keypoints.keypoints"/>
    <input name="candidates" from="candidates.candidates"/>
    <input name="geometry" from="geometry.geometry"/>
  </include>
  <output name="world" from="world.scene" doc="the scans in the world frame, as read"/>
  <output name="scene" from="remove.scene" doc="the scans as every later stage sees them (resampled, objects removed where asked)"/>
  <output name="normals" from="normals.normals"/>
  <output name="keypoints" from="keypoints.keypoints"/>
  <output name="candidates" from="candidates.candidates" doc="the labelled candidate lattice"/>
  <output name="geometry" from="geometry.geometry" doc="the candidates' geometric descriptors (computed only where read)"/>
  <output name="samples" from="features.samples" doc="the samples of the feature set"/>
</graph>
