<?xml version="1.0"?>
<!-- Training set from the scans as they are (train_remove_class, when set, is taken out
     first). Defines train_* (preprocess.xml) and balance. Included by train_core.xml. -->
<graph name="train_objects_present">
  <include file="preprocess.xml" prefix="train_">
    <var name="source" value="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${train_remove_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <node id="balance" stage="samples.balance">
    <param name="max_samples" value="${max_train_samples}"/>
    <param name="extraction_negative_share" value="${train_negative_share}"/>
    <input port="samples" from="train_features.samples"/>
  </node>
</graph>
