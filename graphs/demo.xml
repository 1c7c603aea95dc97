<?xml version="1.0"?>
<!-- The README's main job: synthesise scanned rooms of five place categories, train a
     trash-bin context model on some, evaluate it on rooms it has never seen beside its
     geometric competitors (proximity, height, height_wall, height_support, geometry, support_band, geometry_bins, geometry_bins_extent; paired differences)
     - and on unseen rooms from which every trash bin was removed (the context is there,
     the object is not: the thesis's central case) - and write the heat maps, the E-curve
     and reliability plots and the metrics into the run folder (scripts/demo.sh adds
     report.html). -->
<graph name="demo" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="train_rooms" value="10"/>
  <var name="test_rooms" value="5"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="max_train_samples" value="4000"/>
  <var name="distractors" value="0" doc="clutter of a bin's size per room (boxes, bags, potted plants; scene.synthesize), in every room"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="id_prefix" value="train"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="distractors" value="${distractors}"/>
  </node>
  <node id="synth_test" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="1000"/>
    <param name="id_prefix" value="test"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="distractors" value="${distractors}"/>
  </node>
  <node id="synth_removed" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="2000"/>
    <param name="id_prefix" value="removed"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="distractors" value="${distractors}"/>
  </node>
  <include file="parts/evaluate_core.xml" pass="object_class object_size max_train_samples">
    <input name="train_source" from="synth_train.scenes"/>
    <input name="test_source" from="synth_test.scenes"/>
  </include>
  <!-- The bins are scanned, then their points are taken out (scene.remove_objects, in the
       shared preprocessing): positives are the candidates within r of the removed points,
       the rule training uses; the scan keeps the bin's shadow, as a real scan would. -->
  <include file="parts/heldout.xml" prefix="removed_" pass="object_class object_size">
    <input name="test_source" from="synth_removed.scenes"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="title" value="rooms with the object removed"/>
    <input name="model_source" from="train.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
</graph>
