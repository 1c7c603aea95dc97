<?xml version="1.0"?>
<!-- Synthetic scanned rooms with ground truth (what `ctx3d synthesize` runs): PCD files,
     sidecars with the label legend and place category, object tables, and scenes.txt
     (a scene list the reader takes) in the run folder's scenes/. -->
<graph name="synthesize" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="rooms" value="5"/>
  <var name="seed" value="1"/>
  <var name="first" value="0"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="rooms_per_scene" value="1"/>
  <var name="views" value="12"/>
  <var name="leaf" value="0.02"/>
  <var name="remove" value=""/>
  <var name="appliances" value="false" doc="also place refrigerators, stoves, bathtubs and coat racks (the place graphs' discriminative classes)"/>
  <var name="distractors" value="0" doc="tries per room at clutter of a trash bin's size (boxes, bags, potted plants) on the floor"/>
  <var name="room_sizes" value="place" doc="room width and depth: place (each place its own range) or shared (one range for every place, so size tells nothing)"/>
  <var name="styles" value="walls" doc="placement styles, one drawn per room (walls, open, fixtures)"/>
  <var name="export" value="none" doc="also write each room in a dataset's layout under export/ (scannet, s3dis)"/>
  <var name="write" value="true" doc="write the scans (PCD, sidecars, scene list); false with an export writes the export alone"/>
  <node id="synth" stage="scene.synthesize">
    <param name="rooms" value="${rooms}"/>
    <param name="seed" value="${seed}"/>
    <param name="first" value="${first}"/>
    <param name="places" value="${places}"/>
    <param name="rooms_per_scene" value="${rooms_per_scene}"/>
    <param name="views" value="${views}"/>
    <param name="leaf" value="${leaf}"/>
    <param name="remove" value="${remove}"/>
    <param name="appliances" value="${appliances}"/>
    <param name="room_sizes" value="${room_sizes}"/>
    <param name="distractors" value="${distractors}"/>
    <param name="styles" value="${styles}"/>
    <param name="export" value="${export}"/>
    <param name="write" value="${write}"/>
    <param name="kb" value="${data}/kb"/>
  </node>
</graph>
