<?xml version="1.0"?>
<!-- Context models for six object classes (slots class_1 ... class_6), trained on the
     training rooms from ${train_source}. The classes share one object size, so the
     frames, normals and QPoints of the rooms are computed once; candidates (labels),
     features, balancing and the SVM are per class. Models: train_1.model ... train_6.model. -->
<graph name="place_models">
  <input name="train_source" type="scene" doc="the training rooms"/>
  <var name="class_1" value="" doc="object class of slot 1"/>
  <var name="class_2" value="" doc="object class of slot 2"/>
  <var name="class_3" value="" doc="object class of slot 3"/>
  <var name="class_4" value="" doc="object class of slot 4"/>
  <var name="class_5" value="" doc="object class of slot 5"/>
  <var name="class_6" value="" doc="object class of slot 6"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="max_train_samples" value="3000"/>
  <var name="gamma" value="0.01"/>
  <var name="train_negative_share" value="0.25"/>
  <node id="train_world" stage="scene.transform"><input port="scene" from="${train_source}"/></node>
  <node id="train_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="train_world.scene"/></node>
  <node id="train_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="train_world.scene"/></node>
  <node id="cand_1" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_1}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_1" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_1.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_1" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_1.samples"/></node>
  <node id="train_1" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_1.samples"/></node>
  <node id="cand_2" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_2}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_2" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_2.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_2" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_2.samples"/></node>
  <node id="train_2" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_2.samples"/></node>
  <node id="cand_3" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_3}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_3" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_3.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_3" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_3.samples"/></node>
  <node id="train_3" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_3.samples"/></node>
  <node id="cand_4" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_4}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_4" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_4.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_4" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_4.samples"/></node>
  <node id="train_4" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_4.samples"/></node>
  <node id="cand_5" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_5}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_5" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_5.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_5" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_5.samples"/></node>
  <node id="train_5" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_5.samples"/></node>
  <node id="cand_6" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${class_6}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features_6" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand_6.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance_6" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features_6.samples"/></node>
  <node id="train_6" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance_6.samples"/></node>
  <output name="model_1" from="train_1.model" doc="slot 1's context model"/>
  <output name="model_2" from="train_2.model" doc="slot 2's context model"/>
  <output name="model_3" from="train_3.model" doc="slot 3's context model"/>
  <output name="model_4" from="train_4.model" doc="slot 4's context model"/>
  <output name="model_5" from="train_5.model" doc="slot 5's context model"/>
  <output name="model_6" from="train_6.model" doc="slot 6's context model"/>
</graph>
