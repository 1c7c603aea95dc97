<?xml version="1.0"?>
<!-- One object class of the place classifier, included once per class with a prefix
     (c1_, c2_, ...): its context model trained on the training rooms (labelled candidates,
     features, balancing, SVM), its predictions on the validation, test and removed-object
     sets (place_set.xml), and the removal of its objects from ${remove_source} - chained
     class after class, so the last class's <prefix>remove.scene holds the test rooms
     without any of the classes (context present, objects absent). -->
<graph name="place_class">
  <var name="cls" value="" doc="the object class"/>
  <var name="object_size" value="0.2"/>
  <var name="max_train_samples" value="3000"/>
  <var name="gamma" value="0.01"/>
  <var name="train_negative_share" value="0.25"/>
  <var name="remove_source" value="" doc="scenes to take this class's objects out of (the previous class's remove.scene)"/>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${cls}"/>
    <input port="scene" from="train_world.scene"/></node>
  <node id="features" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="train_world.scene"/><input port="normals" from="train_normals.normals"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="train_keypoints.keypoints"/>
  </node>
  <node id="balance" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/><input port="samples" from="features.samples"/></node>
  <node id="train" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="balance.samples"/></node>
  <node id="predict_val" stage="svm.predict"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="val_features.samples"/>
    <input port="candidates" from="val_candidates.candidates"/></node>
  <node id="predict_test" stage="svm.predict"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/></node>
  <node id="predict_removed" stage="svm.predict"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="removed_features.samples"/>
    <input port="candidates" from="removed_candidates.candidates"/></node>
  <node id="remove" stage="scene.remove_objects"><param name="object_class" value="${cls}"/>
    <input port="scene" from="${remove_source}"/></node>
</graph>
