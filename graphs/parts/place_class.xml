<?xml version="1.0"?>
<!-- One object class of the place classifier, included once per class with a prefix
     (c1_, c2_, ...): its context model trained on the training rooms (labelled candidates,
     features, balancing, SVM), its predictions on the validation, test and removed-object
     sets (place_set.xml), and the removal of its objects from ${remove_source} - chained
     class after class, so the last class's <prefix>remove.scene holds the test rooms
     without any of the classes (context present, objects absent). Only the test set is
     required: the validation and removed-object predictions and the removal run where an
     includer connects their inputs and reads them (nyu_place.xml predicts on one set). -->
<graph name="place_class">
  <var name="cls" value="" doc="the object class"/>
  <var name="object_size" value="0.2"/>
  <var name="max_train_samples" value="3000"/>
  <var name="gamma" value="0.01"/>
  <var name="train_negative_share" value="0.25"/>
  <var name="training_set" value="balance" doc="what the context model trains on: balance, every positive and twice as many random negatives (the thesis); mine, that set plus the negatives a first model on it scores highest (samples.hard_negatives, hard_k per positive)"/>
  <var name="hard_k" value="1" doc="training_set=mine: hard negatives added per positive"/>
  <input name="remove_source" type="scene" optional="true" doc="scenes to take this class's objects out of (the previous class's remove.scene)"/>
  <input name="train_scene" type="scene" doc="the training rooms in the world frame"/>
  <input name="train_normals" type="normals"/>
  <input name="train_keypoints" type="keypoints"/>
  <input name="val_samples" type="samples" optional="true" doc="the validation rooms' features (place_set.xml)"/>
  <input name="val_candidates" type="candidates" optional="true"/>
  <input name="test_samples" type="samples" doc="the test rooms' features"/>
  <input name="test_candidates" type="candidates"/>
  <input name="removed_samples" type="samples" optional="true" doc="the removed-object rooms' features"/>
  <input name="removed_candidates" type="candidates" optional="true"/>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="${object_size}"/><param name="object_class" value="${cls}"/>
    <input port="scene" from="${train_scene}"/></node>
  <node id="features" stage="features.context_vfh">
    <param name="object_size" value="${object_size}"/>
    <param name="negative_share" value="${train_negative_share}"/>
    <input port="scene" from="${train_scene}"/><input port="normals" from="${train_normals}"/>
    <input port="candidates" from="cand.candidates"/><input port="keypoints" from="${train_keypoints}"/>
  </node>
  <node id="balance" stage="samples.balance"><param name="max_samples" value="${max_train_samples}"/>
    <param name="extraction_negative_share" value="${train_negative_share}"/><input port="samples" from="features.samples"/></node>
  <node id="first" stage="svm.train" run="if-used"><param name="gamma" value="${gamma}"/><input port="samples" from="balance.samples"/></node>
  <node id="mine" stage="samples.hard_negatives" run="if-used"><param name="k" value="${hard_k}"/>
    <input port="model" from="first.model"/><input port="samples" from="features.samples"/><input port="training_set" from="balance.samples"/></node>
  <node id="train" stage="svm.train"><param name="gamma" value="${gamma}"/><input port="samples" from="${training_set}.samples"/></node>
  <node id="predict_val" stage="svm.predict" run="if-used"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="${val_samples}"/>
    <input port="candidates" from="${val_candidates}"/></node>
  <node id="predict_test" stage="svm.predict"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="${test_samples}"/>
    <input port="candidates" from="${test_candidates}"/></node>
  <node id="predict_removed" stage="svm.predict" run="if-used"><param name="object_class" value="${cls}"/>
    <input port="model" from="train.model"/><input port="samples" from="${removed_samples}"/>
    <input port="candidates" from="${removed_candidates}"/></node>
  <node id="remove" stage="scene.remove_objects" run="if-used"><param name="object_class" value="${cls}"/>
    <input port="scene" from="${remove_source}"/></node>
  <output name="val" from="predict_val.probabilities" doc="probabilities on the validation rooms"/>
  <output name="test" from="predict_test.probabilities" doc="on the test rooms"/>
  <output name="removed" from="predict_removed.probabilities" doc="on the rooms with the classes removed"/>
  <output name="remove" from="remove.scene" doc="remove_source without this class's objects"/>
</graph>
