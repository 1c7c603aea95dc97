<?xml version="1.0"?>
<!-- Place classification (thesis chapter 4) on synthetic rooms: context models for six
     object classes are trained on training rooms, predicted on held-out rooms, and
     place.score turns the predictions into place scores (eqs. 4.3, 4.4) with weights
     p(place | object) estimated from the training rooms' annotations (place.kb,
     source=rooms): accuracy and confusion matrix over the five place categories.
     The classes are variables: --set class_1="trash bin" ... class_6. -->
<graph name="place_classify" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train_rooms" value="20"/>
  <var name="test_rooms" value="10"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="class_1" value="trash bin"/>
  <var name="class_2" value="telephone"/>
  <var name="class_3" value="computer mouse"/>
  <var name="class_4" value="whiteboard wiper"/>
  <var name="class_5" value="tap"/>
  <var name="class_6" value="towel"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="2"/>
    <param name="id_prefix" value="train"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="synth_test" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="2"/>
    <param name="first" value="1000"/>
    <param name="id_prefix" value="test"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <include file="parts/place_models.xml">
    <var name="train_source" value="synth_train.scenes"/>
  </include>
  <node id="kb" stage="place.kb">
    <param name="source" value="rooms"/>
    <param name="classes" value="${class_1},${class_2},${class_3},${class_4},${class_5},${class_6}"/>
    <input port="scenes" from="train_world.scene"/>
  </node>
  <include file="parts/place_predict.xml">
    <var name="test_source" value="synth_test.scenes"/>
  </include>
</graph>
