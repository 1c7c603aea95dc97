<?xml version="1.0"?>
<!-- Context without the object, at scale, on synthetic rooms: train a context model of one
     class on train_rooms rooms, then scan test_rooms unseen rooms WITH the objects and take
     the class's points out (scene.remove_objects; fill_holes=true also fills the support
     surface under them) and evaluate beside the geometric competitors with paired
     differences, instances and success@k (removed_metrics.json, removed_competitors.csv).
     Restrict `places` to the categories where the class occurs, so every test room has one.
     Held-out style: train on rooms of one placement style and test on rooms of another
     that shares no rule for the object (--set train_styles=walls --set test_styles=open);
     the feature set is a variable too (--set feature_set=context_geometry).
     --set scan_without="trash bin" scans the test rooms without the bins instead of cutting
     them out of the scan: nothing under them is missing, so no hole and no fill to detect;
     --set train_scan_without="trash bin" trains on rooms scanned the same way (the surroundings).
       ctx3d run graphs/synthetic_removed.xml --set object_class="computer mouse" \
         --set object_size=0.2 --set places=office --set test_rooms=30 -->
<graph name="synthetic_removed" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="object_class" value="trash bin"/>
  <var name="object_size" value="0.3"/>
  <var name="train_rooms" value="10"/>
  <var name="test_rooms" value="30"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="train_places" value="${places}" doc="categories of the training rooms"/>
  <var name="max_train_samples" value="4000"/>
  <var name="fill_holes" value="false"/>
  <var name="scan_without" value="" doc="classes the test rooms are scanned without (their points scanned apart into the removed points): the floor under a removed bin is scanned, not cut or filled. Set it to the object_class for the clean protocol"/>
  <var name="train_first" value="0" doc="index of the first training room (another value: a second training draw, for confirming a result)"/>
  <var name="test_first" value="3000" doc="index of the first test room (another value: an independent test set, for confirming a result)"/>
  <var name="train_scan_without" value="" doc="the same for the training rooms: set it to the object_class to train on the surroundings (positives where a bin stood, no sample sees one)"/>
  <var name="train_styles" value="walls" doc="placement styles of the training rooms (scene.synthesize styles)"/>
  <var name="test_styles" value="walls" doc="placement styles of the test rooms: another style than training tests rooms the generator never made for the model"/>
  <var name="test_pose" value="auto" doc="scene.transform pose of the test rooms: auto reads the generator's pose from VIEWPOINT; estimate fits the frame to the floor, its heading the sensor's, so the walls are off the lattice's axes"/>
  <var name="test_footprint" value="false" doc="test candidates only over the scan's footprint (scene.candidates footprint): with test_pose=estimate, no cells outside the walls"/>
  <var name="test_enclosed" value="false" doc="test candidates only inside the scan's outline (scene.candidates enclosed): with test_pose=estimate, not even the band outside the walls that test_footprint keeps"/>
  <var name="distractors" value="0" doc="clutter of a bin's size per room (boxes, bags, potted plants; scene.synthesize), in training and test rooms"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${train_places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="${train_first}"/>
    <param name="id_prefix" value="train"/>
    <param name="remove" value="${train_scan_without}"/>
    <param name="removed_points" value="true"/>
    <param name="styles" value="${train_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="distractors" value="${distractors}"/>
  </node>
  <node id="synth_removed" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="first" value="${test_first}"/>
    <param name="id_prefix" value="removed"/>
    <param name="remove" value="${scan_without}"/>
    <param name="removed_points" value="true"/>
    <param name="styles" value="${test_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
    <param name="distractors" value="${distractors}"/>
  </node>
  <include file="parts/train_core.xml" pass="object_class object_size max_train_samples">
    <input name="train_source" from="synth_train.scenes"/>
  </include>
  <include file="parts/heldout.xml" prefix="removed_" pass="object_class object_size fill_holes">
    <input name="test_source" from="synth_removed.scenes"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="title" value="rooms with the object removed"/>
    <var name="pose" value="${test_pose}"/>
    <var name="footprint" value="${test_footprint}"/>
    <var name="enclosed" value="${test_enclosed}"/>
    <input name="model_source" from="train.model"/>
    <input name="train_candidates" from="train_candidates.candidates"/>
    <input name="train_geometry" from="train_geometry.geometry"/>
    <input name="bins_model" from="bins_fit.model"/>
  </include>
</graph>
