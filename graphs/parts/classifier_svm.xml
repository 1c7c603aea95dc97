<?xml version="1.0"?>
<!-- The classifier of train_core.xml when classifier=svm (the default): LIBSVM C-SVC with
     Platt probabilities (svm.train); predict_core.xml then runs svm.predict. train_core.xml passes
     weight_positive; kernel, C and gamma are set here (--set C=10). -->
<graph name="classifier_svm">
  <input name="samples" type="samples" doc="the balanced training set"/>
  <var name="kernel" value="rbf" doc="svm.train's kernel"/>
  <var name="C" value="1"/>
  <var name="gamma" value="0.01"/>
  <var name="weight_positive" value="1" doc="LIBSVM -w1: the positive class's weight"/>
  <node id="train" stage="svm.train">
    <param name="kernel" value="${kernel}"/>
    <param name="C" value="${C}"/>
    <param name="gamma" value="${gamma}"/>
    <param name="weight_positive" value="${weight_positive}"/>
    <input port="samples" from="${samples}"/>
  </node>
  <output name="model" from="train.model"/>
</graph>
