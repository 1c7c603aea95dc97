<?xml version="1.0"?>
<!-- A sweep over the classifier's parameters (the thesis compared 80 configurations of
     weights and gamma). Every node no swept parameter reaches — reading, transforms,
     normals, features, balancing — is computed once and shared; the training, prediction
     and evaluation nodes run once per variant, in parallel. The run folder's sweep.csv
     has a row per variant with its E(5%), AUROC and AP, the best marked. -->
<graph name="sweep" seed="1">
  <include file="evaluate_context.xml">
    <var name="train_glob" value="learn1*.pcd"/>
    <var name="test_glob" value="test1?.pcd"/>
    <var name="max_train_samples" value="3000"/>
  </include>
  <sweep objective="evaluate.model.E(5%)" goal="max">
    <axis param="train.C" values="1,10"/>
    <axis param="train.gamma" values="0.003,0.01,0.03"/>
    <axis param="train.weight_positive" values="1,3"/>
  </sweep>
</graph>
