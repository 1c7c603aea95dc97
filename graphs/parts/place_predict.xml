<?xml version="1.0"?>
<!-- The place classifier on rooms from ${test_source}: frames, normals, QPoints, candidates
     and features once; the six context models (train_1 ... train_6 from place_models.xml)
     predict on them; place.score combines the predictions with the knowledge base from
     ${kb_source} (eqs. 4.3, 4.4): places.csv, confusion.csv, accuracy. -->
<graph name="place_predict">
  <input name="test_source" type="scene" doc="the rooms to classify"/>
  <input name="kb_source" type="table" doc="the knowledge base p(place | object)"/>
  <input name="model_1" type="model" doc="slot 1's context model"/>
  <input name="model_2" type="model" doc="slot 2's context model"/>
  <input name="model_3" type="model" doc="slot 3's context model"/>
  <input name="model_4" type="model" doc="slot 4's context model"/>
  <input name="model_5" type="model" doc="slot 5's context model"/>
  <input name="model_6" type="model" doc="slot 6's context model"/>
  <var name="class_1" value="" doc="object class of slot 1"/>
  <var name="class_2" value="" doc="object class of slot 2"/>
  <var name="class_3" value="" doc="object class of slot 3"/>
  <var name="class_4" value="" doc="object class of slot 4"/>
  <var name="class_5" value="" doc="object class of slot 5"/>
  <var name="class_6" value="" doc="object class of slot 6"/>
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
    <input port="model" from="${model_1}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_2" stage="svm.predict"><param name="object_class" value="${class_2}"/>
    <input port="model" from="${model_2}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_3" stage="svm.predict"><param name="object_class" value="${class_3}"/>
    <input port="model" from="${model_3}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_4" stage="svm.predict"><param name="object_class" value="${class_4}"/>
    <input port="model" from="${model_4}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_5" stage="svm.predict"><param name="object_class" value="${class_5}"/>
    <input port="model" from="${model_5}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_6" stage="svm.predict"><param name="object_class" value="${class_6}"/>
    <input port="model" from="${model_6}"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="place" stage="place.score">
    <param name="threshold" value="${threshold}"/>
    <input port="probabilities" from="predict_1.probabilities predict_2.probabilities predict_3.probabilities predict_4.probabilities predict_5.probabilities predict_6.probabilities"/>
    <input port="scenes" from="test_world.scene"/>
    <input port="kb" from="${kb_source}"/>
  </node>
  <output name="places" from="place.places" doc="per room: true and predicted place, the scores"/>
</graph>
