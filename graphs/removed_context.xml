<?xml version="1.0"?>
<!-- The thesis's central case on any labelled scans: train a context model on the training
     scenes, then evaluate it on the test scenes three ways, each beside the geometric
     competitors with paired differences:
       metrics.json          the objects present (what a detector answers: see proximity);
       removed_metrics.json  the objects' points taken out (scene.remove_objects), positives
                             are the candidates within r of the removed points;
       filled_metrics.json   the same, with the support surface under each removed object
                             filled at the scan's local density (no hole gives it away).
     removed_training=surroundings answers each removed set with a model trained on the
     training scans with their objects taken out the same way (cut; cut and filled).
     Defaults: the mOSD tabletop scans (objects on a table). Any labelled scans work:
       ctx3d run graphs/removed_context.xml --set train=DIR --set test=DIR \
         --set object_class="trash bin" --set object_size=0.3 --set reference=floor -->
<graph name="removed_context" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train" value="${data}/mosd"/>
  <var name="train_glob" value="learn1*.pcd"/>
  <var name="test" value="${data}/mosd"/>
  <var name="test_glob" value="test1?.pcd"/>
  <var name="labels" value="mosd"/>
  <var name="reference" value="support"/>
  <var name="object_class" value="object"/>
  <var name="object_size" value="0.1"/>
  <var name="normal_radius" value="0.015"/>
  <var name="max_train_samples" value="4000"/>
  <var name="train_negative_share" value="1"/>
  <var name="removed_training" value="present" doc="what answers the removed sets: present (the model above) or surroundings (a model per set, trained on the training scans with their objects cut, or cut and filled; see parts/removed_sets_surroundings.xml for what it learns on real scans)"/>
  <var name="removed_feature_set" value="context_geometry" doc="with removed_training=surroundings: those models' samples (preprocess.xml feature_set)"/>
  <node id="train_read" stage="scene.read">
    <param name="path" value="${train}"/>
    <param name="glob" value="${train_glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <node id="test_read" stage="scene.read">
    <param name="path" value="${test}"/>
    <param name="glob" value="${test_glob}"/>
    <param name="labels" value="${labels}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <include file="parts/evaluate_core.xml" pass="reference object_class object_size normal_radius max_train_samples train_negative_share">
    <input name="train_source" from="train_read.scenes"/>
    <input name="test_source" from="test_read.scenes"/>
  </include>
  <!-- The two removed sets: parts/removed_sets_${removed_training}.xml. -->
  <include file="parts/removed_sets_${removed_training}.xml" pass="reference object_class object_size normal_radius max_train_samples train_negative_share removed_feature_set">
    <input name="train_source" from="train_read.scenes"/>
    <input name="test_source" from="test_read.scenes"/>
    <input name="model_source" from="train.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
</graph>
