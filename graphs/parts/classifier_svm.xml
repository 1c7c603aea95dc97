<?xml version="1.0"?>
<!-- The classifier of train_core.xml when classifier=svm (the default): LIBSVM C-SVC with
     Platt probabilities (svm.train); predict_core.xml then runs svm.predict. Its variables
     (kernel, C, gamma, weight_positive) are train_core.xml's. -->
<graph name="classifier_svm">
  <node id="train" stage="svm.train">
    <param name="kernel" value="${kernel}"/>
    <param name="C" value="${C}"/>
    <param name="gamma" value="${gamma}"/>
    <param name="weight_positive" value="${weight_positive}"/>
    <input port="samples" from="balance.samples"/>
  </node>
</graph>
