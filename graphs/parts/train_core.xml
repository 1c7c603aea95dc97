<?xml version="1.0"?>
<!-- Training half of the method, given scenes: preprocessing (prefix train_), balancing
     (all positives + k times as many negatives), an SVM with probabilities, and the model
     written to model.ctx3d. Included by train_context.xml, evaluate_core.xml. -->
<graph name="train_core">
  <var name="train_source" value="" doc="training scenes: an output of the including graph"/>
  <var name="kernel" value="rbf"/>
  <var name="C" value="1"/>
  <var name="gamma" value="0.01"/>
  <var name="weight_positive" value="1"/>
  <var name="max_train_samples" value="6000" doc="cap on the balanced training set (thesis-sized: about 7,500)"/>
  <var name="train_negative_share" value="0.25" doc="negatives kept at extraction; balancing keeps k per positive of them"/>
  <var name="train_remove_class" value="" doc="train on the surroundings: take this class out of the training scans first ('': train with the objects present)"/>
  <var name="train_fill_holes" value="false" doc="fill the support surface under the objects taken out of the training scans"/>
  <include file="preprocess.xml" prefix="train_">
    <var name="source" value="${train_source}"/>
    <var name="negative_share" value="${train_negative_share}"/>
    <var name="remove_class" value="${train_remove_class}"/>
    <var name="fill_holes" value="${train_fill_holes}"/>
  </include>
  <node id="balance" stage="samples.balance">
    <param name="max_samples" value="${max_train_samples}"/>
    <input port="samples" from="train_features.samples"/>
  </node>
  <node id="train" stage="svm.train">
    <param name="kernel" value="${kernel}"/>
    <param name="C" value="${C}"/>
    <param name="gamma" value="${gamma}"/>
    <param name="weight_positive" value="${weight_positive}"/>
    <input port="samples" from="balance.samples"/>
  </node>
  <node id="save_model" stage="model.write">
    <input port="model" from="train.model"/>
  </node>
</graph>
