<?xml version="1.0"?>
<!-- The classifier of train_core.xml when classifier=gbt: gradient-boosted trees (XGBoost,
     binary logistic; gbt.train); predict_core.xml then runs gbt.predict. train_core.xml passes
     weight_positive (here XGBoost's scale_pos_weight); the other parameters of gbt.train
     keep their defaults unless set (--set train.subsample=0.5, ...). -->
<graph name="classifier_gbt">
  <input name="samples" type="samples" doc="the balanced training set"/>
  <var name="weight_positive" value="1" doc="XGBoost's scale_pos_weight"/>
  <var name="rounds" value="200" doc="gbt: boosting rounds (trees)"/>
  <var name="max_depth" value="6" doc="gbt: maximum depth of a tree"/>
  <var name="eta" value="0.1" doc="gbt: learning rate"/>
  <node id="train" stage="gbt.train">
    <param name="rounds" value="${rounds}"/>
    <param name="max_depth" value="${max_depth}"/>
    <param name="eta" value="${eta}"/>
    <param name="weight_positive" value="${weight_positive}"/>
    <input port="samples" from="${samples}"/>
  </node>
  <output name="model" from="train.model"/>
</graph>
