<?xml version="1.0"?>
<!-- Training on the surroundings: object_class is taken out of the training scans before
     anything looks at them, so the positives are the candidates where an object stood and
     no sample sees one (the thesis's case: the context is present, the object is not).
     Defines train_* (preprocess.xml) and balance. Included by train_core.xml. -->
<graph name="train_objects_removed">
  <include file="preprocess.xml" prefix="train_">
    <var name="source" value="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <node id="balance" stage="samples.balance">
    <param name="max_samples" value="${max_train_samples}"/>
    <param name="extraction_negative_share" value="${train_negative_share}"/>
    <input port="samples" from="train_features.samples"/>
  </node>
</graph>
