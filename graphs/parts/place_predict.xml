<?xml version="1.0"?>
<!-- The place classifier on rooms from ${test_source}: frames, normals, QPoints, candidates
     and features once; the six context models (train_1 ... train_6 from place_models.xml)
     predict on them; place.score combines the predictions with the knowledge base from
     ${kb_source} (eqs. 4.3, 4.4): places.csv, confusion.csv, accuracy. -->
<graph name="place_predict">
  <var name="test_source" value=""/>
  <var name="kb_source" value="kb.kb"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="threshold" value="0.5"/>
  <node id="test_world" stage="scene.transform"><input port="scene" from="${test_source}"/></node>
  <node id="test_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_candidates" stage="scene.candidates"><param name="object_size" value="${object_size}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_features" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="test_world.scene"/><input port="normals" from="test_normals.normals"/>
    <input port="candidates" from="test_candidates.candidates"/><input port="keypoints" from="test_keypoints.keypoints"/>
  </node>
  <node id="predict_1" stage="svm.predict"><param name="object_class" value="${class_1}"/>
    <input port="model" from="train_1.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_2" stage="svm.predict"><param name="object_class" value="${class_2}"/>
    <input port="model" from="train_2.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_3" stage="svm.predict"><param name="object_class" value="${class_3}"/>
    <input port="model" from="train_3.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_4" stage="svm.predict"><param name="object_class" value="${class_4}"/>
    <input port="model" from="train_4.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_5" stage="svm.predict"><param name="object_class" value="${class_5}"/>
    <input port="model" from="train_5.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_6" stage="svm.predict"><param name="object_class" value="${class_6}"/>
    <input port="model" from="train_6.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="place" stage="place.score">
    <param name="threshold" value="${threshold}"/>
    <input port="probabilities" from="predict_1.probabilities predict_2.probabilities predict_3.probabilities predict_4.probabilities predict_5.probabilities predict_6.probabilities"/>
    <input port="scenes" from="test_world.scene"/>
    <input port="kb" from="${kb_source}"/>
  </node>
</graph>
