<?xml version="1.0"?>
<!-- The NYU Depth v2 frames (../shared/data/nyu: a kitchen and an office) through the place
     classifier: context models for six classes the synthetic rooms and SUN RGB-D share are
     trained on synthetic rooms, and the weights p(place | object) come from the NYU40
     presence statistics merged with SUN RGB-D's (place.kb source=nyu40,sunrgbd; SUN
     RGB-D alone has no kitchen). -->
<graph name="nyu_place" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="scenes" value="${data}/nyu"/>
  <var name="glob" value="nyu_*.pcd"/>
  <var name="train_rooms" value="20"/>
  <var name="class_1" value="keyboard"/>
  <var name="class_2" value="monitor"/>
  <var name="class_3" value="mug"/>
  <var name="class_4" value="books"/>
  <var name="class_5" value="counter"/>
  <var name="class_6" value="desk"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="appliances" value="false" doc="training rooms with refrigerators, stoves, bathtubs and coat racks (for those classes)"/>
  <var name="threshold" value="0.5" doc="place.score's threshold on the context probabilities"/>
  <var name="kb_places" value="bathroom,bedroom,classroom,dining_room,kitchen,living_room,office" doc="places the knowledge base may answer"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="seed" value="3"/>
    <param name="id_prefix" value="train"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="appliances" value="${appliances}"/>
  </node>
  <!-- The training rooms' frame, normals and QPoints, shared by the six context models. -->
  <node id="train_world" stage="scene.transform"><input port="scene" from="synth_train.scenes"/></node>
  <node id="train_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="train_world.scene"/></node>
  <node id="train_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="train_world.scene"/></node>
  <!-- p(place | object) from NYU40 presence (646 labelled frames, 16 scene types, kitchens
       included) merged with SUN RGB-D's lift table, class and scene names through the
       synonym maps, restricted to the indoor places both frames could be. -->
  <node id="kb" stage="place.kb">
    <param name="source" value="nyu40,sunrgbd"/>
    <param name="nyu40" value="${data}/kb"/>
    <param name="sunrgbd" value="${data}/kb"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
    <param name="classes" value="${class_1},${class_2},${class_3},${class_4},${class_5},${class_6}"/>
    <param name="places" value="${kb_places}"/>
  </node>
  <node id="nyu_read" stage="scene.read">
    <param name="path" value="${scenes}"/>
    <param name="glob" value="${glob}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <!-- The frames once (frame, normals, QPoints, candidates, features: place_set.xml), then one
     context model per class (place_class.xml, included once per class), and place.score
     combines their predictions with the knowledge base (eqs. 4.3, 4.4): places.csv,
     confusion.csv, accuracy. -->
  <node id="test_world" stage="scene.transform"><input port="scene" from="nyu_read.scenes"/></node>
  <include file="parts/place_set.xml" prefix="test_" pass="object_size normal_radius">
    <var name="place_step" value="0"/>
    <input name="source" from="test_world.scene"/>
  </include>
  <include file="parts/place_class.xml" prefix="c1_" pass="object_size"><var name="cls" value="${class_1}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c2_" pass="object_size"><var name="cls" value="${class_2}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c3_" pass="object_size"><var name="cls" value="${class_3}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c4_" pass="object_size"><var name="cls" value="${class_4}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c5_" pass="object_size"><var name="cls" value="${class_5}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c6_" pass="object_size"><var name="cls" value="${class_6}"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/></include>
  <node id="place" stage="place.score">
    <param name="threshold" value="${threshold}"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities"/>
    <input port="scenes" from="test_world.scene"/>
    <input port="kb" from="kb.kb"/>
  </node>
  <!-- The upper bound: naive Bayes on the frames' labelled presence and absence of the same
       classes (presence_nb_places.csv). Perfect context models could not do better. -->
  <node id="presence" stage="place.score"><param name="method" value="presence_nb"/><param name="prefix" value="presence_nb_"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities"/>
    <input port="scenes" from="test_world.scene"/><input port="kb" from="kb.kb"/></node>
</graph>
