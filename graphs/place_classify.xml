<?xml version="1.0"?>
<!-- Place classification (thesis chapter 4): context models for six object classes are
     trained on synthetic training rooms, predicted on held-out rooms, and place.score turns
     the predictions into place scores (eqs. 4.3, 4.4) with weights p(place | object)
     estimated from the training rooms' annotations (place.kb, source=rooms). Reports the
     accuracy and the confusion matrix over the five place categories (places.csv,
     confusion.csv), and each class's E curve. The classes are variables:
     --set class_bin="trash bin" ... ; all share one object size so the held-out rooms'
     features are computed once. -->
<graph name="place_classify" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train_rooms" value="20"/>
  <var name="test_rooms" value="10"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="max_train_samples" value="3000"/>
  <var name="gamma" value="0.01"/>
  <var name="class_bin" value="trash bin"/>
  <var name="class_phone" value="telephone"/>
  <var name="class_mouse" value="computer mouse"/>
  <var name="class_wiper" value="whiteboard wiper"/>
  <var name="class_tap" value="tap"/>
  <var name="class_towel" value="towel"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="2"/>
    <param name="id_prefix" value="train"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="synth_test" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="2"/>
    <param name="first" value="1000"/>
    <param name="id_prefix" value="test"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <!-- Shared by every class: frames, normals, QPoints; the held-out rooms' candidates and features. -->
  <node id="train_world" stage="scene.transform"><input port="scene" from="synth_train.scenes"/></node>
  <node id="train_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="train_world.scene"/></node>
  <node id="train_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="train_world.scene"/></node>
  <node id="test_world" stage="scene.transform"><input port="scene" from="synth_test.scenes"/></node>
  <node id="test_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_candidates" stage="scene.candidates"><param name="object_size" value="${object_size}"/><input port="scene" from="test_world.scene"/></node>
  <node id="test_features" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="test_world.scene"/><input port="normals" from="test_normals.normals"/>
    <input port="candidates" from="test_candidates.candidates"/><input port="keypoints" from="test_keypoints.keypoints"/>
  </node>
  <!-- trash bin -->
  <node id="cand_bin" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_bin}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_bin" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_bin.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_bin" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_bin.samples"/></node>
  <node id="train_bin" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_bin.samples"/></node>
  <node id="predict_bin" stage="svm.predict"><param name="object_class" value="${class_bin}"/>
    <input port="model" from="train_bin.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <!-- telephone -->
  <node id="cand_phone" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_phone}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_phone" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_phone.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_phone" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_phone.samples"/></node>
  <node id="train_phone" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_phone.samples"/></node>
  <node id="predict_phone" stage="svm.predict"><param name="object_class" value="${class_phone}"/>
    <input port="model" from="train_phone.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <!-- computer mouse -->
  <node id="cand_mouse" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_mouse}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_mouse" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_mouse.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_mouse" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_mouse.samples"/></node>
  <node id="train_mouse" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_mouse.samples"/></node>
  <node id="predict_mouse" stage="svm.predict"><param name="object_class" value="${class_mouse}"/>
    <input port="model" from="train_mouse.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <!-- whiteboard wiper -->
  <node id="cand_wiper" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_wiper}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_wiper" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_wiper.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_wiper" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_wiper.samples"/></node>
  <node id="train_wiper" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_wiper.samples"/></node>
  <node id="predict_wiper" stage="svm.predict"><param name="object_class" value="${class_wiper}"/>
    <input port="model" from="train_wiper.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <!-- tap -->
  <node id="cand_tap" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_tap}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_tap" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_tap.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_tap" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_tap.samples"/></node>
  <node id="train_tap" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_tap.samples"/></node>
  <node id="predict_tap" stage="svm.predict"><param name="object_class" value="${class_tap}"/>
    <input port="model" from="train_tap.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <!-- towel -->
  <node id="cand_towel" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_towel}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_towel" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_towel.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_towel" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_towel.samples"/></node>
  <node id="train_towel" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_towel.samples"/></node>
  <node id="predict_towel" stage="svm.predict"><param name="object_class" value="${class_towel}"/>
    <input port="model" from="train_towel.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="kb" stage="place.kb">
    <param name="source" value="rooms"/>
    <param name="classes" value="${class_bin},${class_phone},${class_mouse},${class_wiper},${class_tap},${class_towel}"/>
    <input port="scenes" from="train_world.scene"/>
  </node>
  <node id="place" stage="place.score">
    <input port="probabilities" from="predict_bin.probabilities predict_phone.probabilities predict_mouse.probabilities predict_wiper.probabilities predict_tap.probabilities predict_towel.probabilities"/>
    <input port="scenes" from="test_world.scene"/>
    <input port="kb" from="kb.kb"/>
  </node>
</graph>
