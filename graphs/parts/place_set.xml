<?xml version="1.0"?>
<!-- One set of rooms made ready for every class's context model at once: normals, QPoints,
     unlabelled candidates and context features of ${source} (scenes in the world frame).
     Included with a prefix per set (val_, test_, removed_); place_class.xml predicts on its
     outputs samples and candidates. -->
<graph name="place_set">
  <input name="source" type="scene" doc="world-frame rooms: an output of the including graph"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="place_step" value="0.2" doc="candidate lattice step for place scoring, m: room statistics need no fine lattice, and at d/2 fifty rooms' samples do not fit in 24 GiB"/>
  <node id="normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="${source}"/></node>
  <node id="keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="${source}"/></node>
  <node id="candidates" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="step" value="${place_step}"/><input port="scene" from="${source}"/></node>
  <node id="features" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="${source}"/><input port="normals" from="normals.normals"/>
    <input port="candidates" from="candidates.candidates"/><input port="keypoints" from="keypoints.keypoints"/>
  </node>
  <output name="samples" from="features.samples" doc="the rooms' context features"/>
  <output name="candidates" from="candidates.candidates" doc="their (unlabelled) candidates"/>
</graph>
