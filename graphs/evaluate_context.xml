<?xml version="1.0"?>
<!-- Train a context model on the training scenes, evaluate it on held-out scenes (split by
     scene, never by point). Defaults: the mOSD tabletop scans, class "object on the table".
     Any list of scenes works: --set train=... --set test=... --set object_class=... -->
<graph name="evaluate_context" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train" value="${data}/mosd"/>
  <var name="train_glob" value="learn*.pcd"/>
  <var name="test" value="${data}/mosd"/>
  <var name="test_glob" value="test*.pcd"/>
  <var name="labels" value="mosd"/>
  <var name="reference" value="support"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.1"/>
  <var name="normal_radius" value="0.015"/>
  <var name="kernel" value="rbf"/>
  <var name="C" value="1"/>
  <var name="gamma" value="0.01"/>
  <var name="weight_positive" value="1"/>
  <var name="max_train_samples" value="6000" doc="cap on the balanced training set (thesis-sized: about 7,500)"/>
  <include file="preprocess.xml" prefix="train_">
    <var name="scenes" value="${train}"/>
    <var name="glob" value="${train_glob}"/>
  </include>
  <include file="preprocess.xml" prefix="test_">
    <var name="scenes" value="${test}"/>
    <var name="glob" value="${test_glob}"/>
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
  <node id="predict" stage="svm.predict">
    <param name="object_class" value="${object_class}"/>
    <input port="model" from="train.model"/>
    <input port="samples" from="test_features.samples"/>
    <input port="candidates" from="test_candidates.candidates"/>
  </node>
  <node id="evaluate" stage="evaluate.context">
    <input port="probabilities" from="predict.probabilities"/>
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="train_candidates" from="train_candidates.candidates"/>
  </node>
  <node id="heatmaps" stage="write.heatmap">
    <input port="candidates" from="test_candidates.candidates"/>
    <input port="probabilities" from="predict.probabilities"/>
    <input port="scene" from="test_world.scene"/>
  </node>
</graph>
