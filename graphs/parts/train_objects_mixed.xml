<?xml version="1.0"?>
<!-- Both: every training scan once as it is (train_*) and once with object_class taken out
     (train_cut_*), balanced into one training set of the same size cap, so the model sees
     the object's surroundings with and without the object. The competitors are fitted on
     the scans as they are (train_geometry). Included by train_core.xml. -->
<graph name="train_objects_mixed">
  <include file="preprocess.xml" prefix="train_">
    <var name="source" value="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${train_remove_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <include file="preprocess.xml" prefix="train_cut_">
    <var name="source" value="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <node id="balance" stage="samples.balance">
    <param name="max_samples" value="${max_train_samples}"/>
    <param name="extraction_negative_share" value="${train_negative_share}"/>
    <input port="samples" from="train_features.samples train_cut_features.samples"/>
  </node>
</graph>
