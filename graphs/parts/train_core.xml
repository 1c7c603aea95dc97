<?xml version="1.0"?>
<!-- Training half of the method, given scenes: preprocessing (prefix train_), balancing
     (all positives + k times as many negatives), an SVM with probabilities, and the model
     written to model.ctx3d. Included by train_context.xml, evaluate_core.xml. -->
<graph name="train_core">
  <input name="train_source" type="scene" doc="training scenes: an output of the including graph"/>
  <var name="model_file" value="model.ctx3d" doc="where model.write puts the model in the run folder (a second included training needs another name)"/>
  <var name="weight_positive" value="1" doc="the positive class's weight (LIBSVM -w1, XGBoost scale_pos_weight)"/>
  <var name="max_train_samples" value="6000" doc="cap on the balanced training set (thesis-sized: about 7,500)"/>
  <var name="train_negative_share" value="0.25" doc="negatives kept at extraction; balancing keeps k per positive of them"/>
  <var name="train_remove_class" value="" doc="train on the surroundings: take this class out of the training scans first ('': train with the objects present)"/>
  <var name="train_fill_holes" value="false" doc="fill the support surface under the objects taken out of the training scans"/>
  <!-- Preprocessing (prefix train_) and the balanced training set (node balance), with the
       objects in the training scans, taken out, or both: parts/train_objects_*.xml. -->
  <var name="train_objects" value="present" doc="present: train on the scans as they are (minus train_remove_class); removed: take object_class out first, so positives are where an object stood and no sample sees one (train on the surroundings); mixed: both in one training set"/>
  <!-- The preprocessing settings, passed on to preprocess.xml (see it for each one). -->
  <var name="reference" value="floor"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.3"/>
  <var name="spacing" value="0"/>
  <var name="normal_radius" value="0.03"/>
  <var name="features" value="features.context_vfh"/>
  <var name="feature_set" value="context"/>
  <var name="geometry_columns" value="height,proximity,vertical,horizontal,free,count"/>
  <include file="train_objects_${train_objects}.xml"
           pass="train_source max_train_samples train_negative_share train_remove_class train_fill_holes reference object_class object_size spacing normal_radius features feature_set geometry_columns">
    <input name="bins_model" from="bins_fit.model"/>
  </include>
  <!-- The binned geometry model on the training candidates, once on all and once without each
       scene; only feature_set=context_geometry_bins reads it (else it does not run). -->
  <node id="bins_fit" stage="geometry.fit_bins" run="if-used">
    <input port="geometry" from="train_geometry.geometry"/>
  </node>
  <!-- The node `train` (input balance.samples, output model): parts/classifier_svm.xml
       (svm.train, the default) or parts/classifier_gbt.xml (gbt.train). -->
  <var name="classifier" value="svm" doc="classifier family: svm (svm.train, svm.predict) or gbt (gradient-boosted trees: gbt.train, gbt.predict)"/>
  <include file="classifier_${classifier}.xml" pass="weight_positive">
    <input name="samples" from="balance.samples"/>
  </include>
  <node id="save_model" stage="model.write">
    <param name="file" value="${model_file}"/>
    <input port="model" from="train.model"/>
  </node>
  <output name="model" from="train.model" doc="the trained model"/>
  <output name="candidates" from="train_candidates.candidates" doc="the training scans' candidates"/>
  <output name="geometry" from="train_geometry.geometry" doc="their geometric descriptors"/>
  <output name="bins_model" from="bins_fit.model" doc="geometry.fit_bins of the training candidates: connect it to heldout.xml / predict_core.xml for feature_set=context_geometry_bins"/>
</graph>
