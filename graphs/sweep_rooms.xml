<?xml version="1.0"?>
<!-- The thesis's parameter search (section 3.2.3: C, gamma and the positive-class weight
     w_1) on synthetic rooms with the objects removed, chosen on validation rooms and tested
     once. Training rooms (train_rooms, seed 1, rooms 0...), validation rooms (val_rooms,
     rooms 2000...) of the training styles, and test rooms (test_rooms, rooms test_first...)
     of test_styles: no room is in two sets. Every variant is trained on the same balanced
     samples and ranked on the validation rooms with object_class cut out (val_*); the
     kernel's selection (node "sweep") takes the model with the best validation E(5%) and
     only that model is evaluated on the test rooms (removed_metrics.json): the test
     numbers choose nothing. sweep.csv lists every variant's validation metrics.
     The sweep's axes are the SVM's (C, gamma, weight), so --set classifier=gbt is refused
     at validation ("stage gbt.train has no parameter 'C'"); sweep the trees on their own axes.
       ctx3d run graphs/sweep_rooms.xml --set test_styles=open --set feature_set=context_geometry -->
<graph name="sweep_rooms" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="train_rooms" value="10"/>
  <var name="val_rooms" value="15"/>
  <var name="test_rooms" value="50"/>
  <var name="test_first" value="3000" doc="index of the first test room"/>
  <var name="train_styles" value="walls" doc="placement styles of the training and validation rooms"/>
  <var name="test_styles" value="walls" doc="placement styles of the test rooms"/>
  <var name="max_train_samples" value="4000"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="id_prefix" value="train"/>
    <param name="styles" value="${train_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="synth_val" stage="scene.synthesize">
    <param name="rooms" value="${val_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="2000"/>
    <param name="id_prefix" value="val"/>
    <param name="styles" value="${train_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="synth_removed" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="${test_first}"/>
    <param name="id_prefix" value="removed"/>
    <param name="styles" value="${test_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <include file="parts/train_core.xml" pass="object_class object_size max_train_samples">
    <input name="train_source" from="synth_train.scenes"/>
  </include>
  <!-- Validation, per variant: the objects cut, as on the test side. -->
  <include file="parts/heldout.xml" prefix="val_" pass="object_class object_size">
    <input name="test_source" from="synth_val.scenes"/>
    <input name="model_source" from="train.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="files_prefix" value="validation_"/>
    <var name="pictures_prefix" value="validation_"/>
    <var name="title" value="validation rooms, objects removed"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
  <!-- Test: once, on the selected model. -->
  <include file="parts/heldout.xml" prefix="removed_" pass="object_class object_size">
    <input name="test_source" from="synth_removed.scenes"/>
    <input name="model_source" from="sweep.model"/>
    <input name="bins_model" from="bins_fit.model"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="title" value="rooms with the object removed, model selected on validation"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
  </include>
  <node id="save_selected" stage="model.write">
    <param name="file" value="selected_model.ctx3d"/>
    <input port="model" from="sweep.model"/>
  </node>
  <sweep objective="val_evaluate.model.E(5%)" goal="max">
    <axis param="train.C" values="1,10"/>
    <axis param="train.gamma" values="0.003,0.01,0.03"/>
    <axis param="train.weight_positive" values="1,3"/>
    <select name="model" from="train.model"/>
  </sweep>
</graph>
