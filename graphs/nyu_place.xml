<?xml version="1.0"?>
<!-- The NYU Depth v2 frames (../shared/data/nyu: a kitchen and an office) through the place
     classifier: context models for six classes the synthetic rooms and SUN RGB-D share are
     trained on synthetic rooms, and the weights p(place | object) come from the NYU40
     presence statistics merged with SUN RGB-D's (place.kb source=nyu40,sunrgbd; SUN
     RGB-D alone has no kitchen). -->
<graph name="nyu_place" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="scenes" value="${data}/nyu"/>
  <var name="glob" value="nyu_*.pcd"/>
  <var name="train_rooms" value="20"/>
  <var name="class_1" value="keyboard"/>
  <var name="class_2" value="monitor"/>
  <var name="class_3" value="mug"/>
  <var name="class_4" value="books"/>
  <var name="class_5" value="counter"/>
  <var name="class_6" value="desk"/>
  <var name="kb_places" value="bathroom,bedroom,classroom,dining_room,kitchen,living_room,office" doc="places the knowledge base may answer"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="seed" value="3"/>
    <param name="id_prefix" value="train"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <include file="parts/place_models.xml" pass="class_1 class_2 class_3 class_4 class_5 class_6">
    <input name="train_source" from="synth_train.scenes"/>
  </include>
  <!-- p(place | object) from NYU40 presence (646 labelled frames, 16 scene types, kitchens
       included) merged with SUN RGB-D's lift table, class and scene names through the
       synonym maps, restricted to the indoor places both frames could be. -->
  <node id="kb" stage="place.kb">
    <param name="source" value="nyu40,sunrgbd"/>
    <param name="nyu40" value="${data}/kb"/>
    <param name="sunrgbd" value="${data}/kb"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
    <param name="classes" value="keyboard,monitor,mug,books,counter,desk"/>
    <param name="places" value="${kb_places}"/>
  </node>
  <node id="nyu_read" stage="scene.read">
    <param name="path" value="${scenes}"/>
    <param name="glob" value="${glob}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <include file="parts/place_predict.xml" pass="class_1 class_2 class_3 class_4 class_5 class_6">
    <input name="test_source" from="nyu_read.scenes"/>
    <input name="kb_source" from="kb.kb"/>
    <input name="model_1" from="train_1.model"/>
    <input name="model_2" from="train_2.model"/>
    <input name="model_3" from="train_3.model"/>
    <input name="model_4" from="train_4.model"/>
    <input name="model_5" from="train_5.model"/>
    <input name="model_6" from="train_6.model"/>
  </include>
</graph>
