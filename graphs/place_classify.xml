<?xml version="1.0"?>
<!-- Place classification (thesis chapter 4) on synthetic rooms, every method beside its
     competitors in one run. Context models for ten classes (one included part per class,
     parts/place_class.xml) are trained on training rooms and predict on three disjoint sets;
     classes 7-10 (refrigerator, stove, bathtub, coat rack) are the generator's appliances
     (scene.synthesize appliances=true), which separate places the first six do not:
     validation rooms (to fit the learned combination and standardise the calibrated
     scores), held-out test rooms, and the first removed_rooms of those test rooms again
     (the generator makes a room from its index, so they are the same rooms) with every
     object of the ten classes taken out (context present, objects absent; thesis 4.3).
     Methods:
       thesis      place.score, eqs. 4.3-4.4, weights p(place | object) from the training
                   rooms' annotations (place.kb source=rooms), with pairs (eq. 4.2);
       calibrated  place.score: prior-corrected probabilities, class scores standardised
                   over the validation rooms;
       calibrated_nb  the same scores turned into P(class present) on the validation rooms'
                   labels, then naive Bayes with the knowledge base's p(object | place);
       learned     place.train/place.classify: multinomial logistic regression on per-room
                   context features (score, coverage, top-k means per class), fitted with
                   cross-validation on the validation rooms only.
     combined    the same classifier on context and geometry features together.
     Competitors: room geometry alone (floor area, footprint, ceiling height, free floor;
     the same classifier), and the knowledge base applied to the ground-truth presence of
     the objects (what perfect context would give); on the removed-object rooms geometry
     is measured on the same rooms without the objects. Methods paired on the same rooms
     (place.compare): place_paired.csv, removed_place_paired.csv. Files: <method>_places.csv,
     <method>_confusion.csv, metrics in the manifest. -->
<graph name="place_classify" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="train_rooms" value="40" doc="rooms the context models learn from (8 per place). 40: chosen over 20 on the validation rooms (CV log-loss of learned 0.222 vs 0.262, of context + geometry 0.082 vs 0.112; calibrated 0.65 vs 0.53), docs/results.md 2026-12-24"/>
  <var name="val_rooms" value="40"/>
  <var name="test_rooms" value="50"/>
  <var name="removed_rooms" value="25" doc="the first of the test rooms, again, with the objects taken out"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="object_size" value="0.2"/>
  <var name="normal_radius" value="0.03"/>
  <var name="place_select" value="log_loss" doc="what chooses the learned methods' penalty by cross-validation on the validation rooms: log_loss (the default since 2026-12-21, confirmed on fresh test rooms; docs/results.md) or accuracy"/>
  <var name="place_clip" value="2" doc="the learned methods' clamp on standardised features (place.train clip; 0: none). 2: chosen among 0, 2, 3, 5 by cross-validated log-loss on the validation rooms (docs/results.md, 2026-12-24)"/>
  <var name="place_lambda" value="0.001,0.01,0.1,1,10" doc="the learned methods' candidate L2 penalties (place.train lambda), chosen among by cross-validation on the validation rooms"/>
  <var name="training_set" value="balance" doc="the context models' training set (parts/place_class.xml): balance, random negatives; mine, plus the hardest negatives of a first model (hard negative mining)"/>
  <var name="calibrated_top_k" value="0" doc="the calibrated methods' class score: 0 the mean prior-corrected probability over all of a room's candidates, k the mean over its k most likely (place.score top_k)"/>
  <var name="class_1" value="trash bin"/>
  <var name="class_2" value="telephone"/>
  <var name="class_3" value="monitor"/>
  <var name="class_4" value="whiteboard"/>
  <var name="class_5" value="sink"/>
  <var name="class_6" value="toilet"/>
  <var name="class_7" value="refrigerator"/>
  <var name="class_8" value="stove"/>
  <var name="class_9" value="bathtub"/>
  <var name="class_10" value="coat rack"/>
  <var name="appliances" value="true" doc="rooms with refrigerators, stoves, bathtubs and coat racks (classes 7-10); false gives the rooms of the results before 2026-12-24, but classes 7-10 then have no positives"/>
  <var name="room_sizes" value="place" doc="the training and validation rooms' sizes (scene.synthesize room_sizes): place, each place its own range (bathrooms small, corridors long), or shared, one range for all, so size and shape tell nothing"/>
  <var name="test_room_sizes" value="${room_sizes}" doc="the test and cut rooms' sizes: shared with room_sizes=place is rooms whose sizes the classifiers never saw tell the place"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/><param name="places" value="${places}"/><param name="seed" value="2"/>
    <param name="id_prefix" value="train"/><param name="kb" value="${data}/kb"/><param name="write" value="false"/><param name="appliances" value="${appliances}"/><param name="room_sizes" value="${room_sizes}"/>
  </node>
  <node id="synth_val" stage="scene.synthesize">
    <param name="rooms" value="${val_rooms}"/><param name="places" value="${places}"/><param name="seed" value="2"/>
    <param name="first" value="500"/><param name="id_prefix" value="val"/><param name="kb" value="${data}/kb"/><param name="write" value="false"/><param name="appliances" value="${appliances}"/><param name="room_sizes" value="${room_sizes}"/>
  </node>
  <node id="synth_test" stage="scene.synthesize">
    <param name="rooms" value="${test_rooms}"/><param name="places" value="${places}"/><param name="seed" value="2"/>
    <param name="first" value="1000"/><param name="id_prefix" value="test"/><param name="kb" value="${data}/kb"/><param name="write" value="false"/><param name="appliances" value="${appliances}"/><param name="room_sizes" value="${test_room_sizes}"/>
  </node>
  <node id="synth_removed" stage="scene.synthesize">
    <param name="rooms" value="${removed_rooms}"/><param name="places" value="${places}"/><param name="seed" value="2"/>
    <param name="first" value="1000"/><param name="id_prefix" value="test"/><param name="kb" value="${data}/kb"/><param name="write" value="false"/><param name="appliances" value="${appliances}"/><param name="room_sizes" value="${test_room_sizes}"/>
  </node>
  <node id="train_world" stage="scene.transform"><input port="scene" from="synth_train.scenes"/></node>
  <node id="train_normals" stage="scene.normals"><param name="radius" value="${normal_radius}"/><input port="scene" from="train_world.scene"/></node>
  <node id="train_keypoints" stage="scene.keypoints"><param name="object_size" value="${object_size}"/><input port="scene" from="train_world.scene"/></node>
  <node id="val_world" stage="scene.transform"><input port="scene" from="synth_val.scenes"/></node>
  <node id="test_world" stage="scene.transform"><input port="scene" from="synth_test.scenes"/></node>
  <node id="removed_world" stage="scene.transform"><input port="scene" from="synth_removed.scenes"/></node>
  <include file="parts/place_set.xml" prefix="val_" pass="object_size normal_radius"><input name="source" from="val_world.scene"/></include>
  <include file="parts/place_set.xml" prefix="test_" pass="object_size normal_radius"><input name="source" from="test_world.scene"/></include>
  <include file="parts/place_set.xml" prefix="removed_" pass="object_size normal_radius"><input name="source" from="c10_remove.scene"/></include>
  <include file="parts/place_class.xml" prefix="c1_" pass="object_size training_set"><var name="cls" value="${class_1}"/><input name="remove_source" from="removed_world.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c2_" pass="object_size training_set"><var name="cls" value="${class_2}"/><input name="remove_source" from="c1_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c3_" pass="object_size training_set"><var name="cls" value="${class_3}"/><input name="remove_source" from="c2_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c4_" pass="object_size training_set"><var name="cls" value="${class_4}"/><input name="remove_source" from="c3_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c5_" pass="object_size training_set"><var name="cls" value="${class_5}"/><input name="remove_source" from="c4_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c6_" pass="object_size training_set"><var name="cls" value="${class_6}"/><input name="remove_source" from="c5_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c7_" pass="object_size training_set"><var name="cls" value="${class_7}"/><input name="remove_source" from="c6_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c8_" pass="object_size training_set"><var name="cls" value="${class_8}"/><input name="remove_source" from="c7_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c9_" pass="object_size training_set"><var name="cls" value="${class_9}"/><input name="remove_source" from="c8_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <include file="parts/place_class.xml" prefix="c10_" pass="object_size training_set"><var name="cls" value="${class_10}"/><input name="remove_source" from="c9_remove.scene"/>
    <input name="train_scene" from="train_world.scene"/><input name="train_normals" from="train_normals.normals"/><input name="train_keypoints" from="train_keypoints.keypoints"/>
    <input name="val_samples" from="val_features.samples"/><input name="val_candidates" from="val_candidates.candidates"/><input name="test_samples" from="test_features.samples"/><input name="test_candidates" from="test_candidates.candidates"/><input name="removed_samples" from="removed_features.samples"/><input name="removed_candidates" from="removed_candidates.candidates"/></include>
  <!-- Per-room feature vectors: context features per class, room geometry, ground-truth presence. -->
  <node id="val_rooms_table" stage="place.features"><param name="prefix" value="val_"/>
    <input port="probabilities" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="scenes" from="val_world.scene"/></node>
  <node id="test_rooms_table" stage="place.features"><param name="prefix" value="test_"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities c7_predict_test.probabilities c8_predict_test.probabilities c9_predict_test.probabilities c10_predict_test.probabilities"/>
    <input port="scenes" from="test_world.scene"/></node>
  <node id="removed_rooms_table" stage="place.features"><param name="prefix" value="removed_"/>
    <input port="probabilities" from="c1_predict_removed.probabilities c2_predict_removed.probabilities c3_predict_removed.probabilities c4_predict_removed.probabilities c5_predict_removed.probabilities c6_predict_removed.probabilities c7_predict_removed.probabilities c8_predict_removed.probabilities c9_predict_removed.probabilities c10_predict_removed.probabilities"/>
    <input port="scenes" from="c10_remove.scene"/></node>
  <!-- learned: context features only; geometry: the competitor. -->
  <node id="learned_fit" stage="place.train"><param name="prefix" value="learned_"/><param name="lambda" value="${place_lambda}"/><param name="select" value="${place_select}"/><param name="clip" value="${place_clip}"/><param name="columns" value="ctx.*"/><input port="features" from="val_rooms_table.features"/></node>
  <node id="geometry_fit" stage="place.train"><param name="prefix" value="geometry_"/><param name="lambda" value="${place_lambda}"/><param name="select" value="${place_select}"/><param name="clip" value="${place_clip}"/><param name="columns" value="geom.*"/><input port="features" from="val_rooms_table.features"/></node>
  <node id="combined_fit" stage="place.train"><param name="prefix" value="combined_"/><param name="lambda" value="${place_lambda}"/><param name="select" value="${place_select}"/><param name="clip" value="${place_clip}"/><param name="columns" value="ctx.*,geom.*"/><input port="features" from="val_rooms_table.features"/></node>
  <node id="combined" stage="place.classify"><param name="prefix" value="combined_"/>
    <input port="model" from="combined_fit.model"/><input port="features" from="test_rooms_table.features"/></node>
  <node id="combined_removed" stage="place.classify"><param name="prefix" value="combined_removed_"/>
    <input port="model" from="combined_fit.model"/><input port="features" from="removed_rooms_table.features"/></node>
  <node id="learned" stage="place.classify"><param name="prefix" value="learned_"/>
    <input port="model" from="learned_fit.model"/><input port="features" from="test_rooms_table.features"/></node>
  <node id="learned_removed" stage="place.classify"><param name="prefix" value="learned_removed_"/>
    <input port="model" from="learned_fit.model"/><input port="features" from="removed_rooms_table.features"/></node>
  <node id="geometry" stage="place.classify"><param name="prefix" value="geometry_"/>
    <input port="model" from="geometry_fit.model"/><input port="features" from="test_rooms_table.features"/></node>
  <node id="geometry_removed" stage="place.classify"><param name="prefix" value="geometry_removed_"/>
    <input port="model" from="geometry_fit.model"/><input port="features" from="removed_rooms_table.features"/></node>
  <!-- The thesis's scorer and the calibrated one, with the training rooms' knowledge base. -->
  <node id="kb" stage="place.kb">
    <param name="source" value="rooms"/>
    <param name="classes" value="${class_1},${class_2},${class_3},${class_4},${class_5},${class_6},${class_7},${class_8},${class_9},${class_10}"/>
    <param name="pairs" value="auto"/>
    <input port="scenes" from="train_world.scene"/>
  </node>
  <node id="thesis" stage="place.score"><param name="method" value="thesis"/><param name="prefix" value="thesis_"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities c7_predict_test.probabilities c8_predict_test.probabilities c9_predict_test.probabilities c10_predict_test.probabilities"/>
    <input port="scenes" from="test_world.scene"/><input port="kb" from="kb.kb"/></node>
  <node id="calibrated" stage="place.score"><param name="method" value="calibrated"/><param name="prefix" value="calibrated_"/><param name="top_k" value="${calibrated_top_k}"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities c7_predict_test.probabilities c8_predict_test.probabilities c9_predict_test.probabilities c10_predict_test.probabilities"/>
    <input port="reference" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="scenes" from="test_world.scene"/><input port="kb" from="kb.kb"/></node>
  <!-- calibrated on the validation rooms themselves (standardised over them): the rooms on
       which a variant of the combination may be chosen (scripts/place_calibrated_variants.py). -->
  <node id="calibrated_val" stage="place.score"><param name="method" value="calibrated"/><param name="prefix" value="calibrated_val_"/><param name="top_k" value="${calibrated_top_k}"/>
    <input port="probabilities" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="reference" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="scenes" from="val_world.scene"/><input port="kb" from="kb.kb"/></node>
  <node id="calibrated_removed" stage="place.score"><param name="method" value="calibrated"/><param name="prefix" value="calibrated_removed_"/><param name="top_k" value="${calibrated_top_k}"/>
    <input port="probabilities" from="c1_predict_removed.probabilities c2_predict_removed.probabilities c3_predict_removed.probabilities c4_predict_removed.probabilities c5_predict_removed.probabilities c6_predict_removed.probabilities c7_predict_removed.probabilities c8_predict_removed.probabilities c9_predict_removed.probabilities c10_predict_removed.probabilities"/>
    <input port="reference" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="scenes" from="c10_remove.scene"/><input port="kb" from="kb.kb"/></node>
  <!-- calibrated_nb: the calibrated scores turned into P(class present) on the validation
       rooms (their labels say which hold each class's context), then naive Bayes with the
       knowledge base's p(object | place), presence and absence both voting. -->
  <node id="calibrated_nb" stage="place.score"><param name="method" value="calibrated_nb"/><param name="prefix" value="calibrated_nb_"/><param name="top_k" value="${calibrated_top_k}"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities c7_predict_test.probabilities c8_predict_test.probabilities c9_predict_test.probabilities c10_predict_test.probabilities"/>
    <input port="reference" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="reference_scenes" from="val_world.scene"/>
    <input port="scenes" from="test_world.scene"/><input port="kb" from="kb.kb"/></node>
  <node id="calibrated_nb_removed" stage="place.score"><param name="method" value="calibrated_nb"/><param name="prefix" value="calibrated_nb_removed_"/><param name="top_k" value="${calibrated_top_k}"/>
    <input port="probabilities" from="c1_predict_removed.probabilities c2_predict_removed.probabilities c3_predict_removed.probabilities c4_predict_removed.probabilities c5_predict_removed.probabilities c6_predict_removed.probabilities c7_predict_removed.probabilities c8_predict_removed.probabilities c9_predict_removed.probabilities c10_predict_removed.probabilities"/>
    <input port="reference" from="c1_predict_val.probabilities c2_predict_val.probabilities c3_predict_val.probabilities c4_predict_val.probabilities c5_predict_val.probabilities c6_predict_val.probabilities c7_predict_val.probabilities c8_predict_val.probabilities c9_predict_val.probabilities c10_predict_val.probabilities"/>
    <input port="reference_scenes" from="val_world.scene"/>
    <input port="scenes" from="c10_remove.scene"/><input port="kb" from="kb.kb"/></node>
  <node id="thesis_removed" stage="place.score"><param name="method" value="thesis"/><param name="prefix" value="thesis_removed_"/>
    <input port="probabilities" from="c1_predict_removed.probabilities c2_predict_removed.probabilities c3_predict_removed.probabilities c4_predict_removed.probabilities c5_predict_removed.probabilities c6_predict_removed.probabilities c7_predict_removed.probabilities c8_predict_removed.probabilities c9_predict_removed.probabilities c10_predict_removed.probabilities"/>
    <input port="scenes" from="c10_remove.scene"/><input port="kb" from="kb.kb"/></node>
  <node id="presence" stage="place.score"><param name="method" value="presence"/><param name="prefix" value="presence_"/>
    <input port="probabilities" from="c1_predict_test.probabilities c2_predict_test.probabilities c3_predict_test.probabilities c4_predict_test.probabilities c5_predict_test.probabilities c6_predict_test.probabilities c7_predict_test.probabilities c8_predict_test.probabilities c9_predict_test.probabilities c10_predict_test.probabilities"/>
    <input port="scenes" from="test_world.scene"/><input port="kb" from="kb.kb"/></node>
  <!-- Paired on the same rooms (issue #16): every method against room geometry, and learned
       against combined; McNemar's exact test on the discordant rooms and the paired
       (exact bootstrap) 95% interval of the accuracy difference: place_paired.csv,
       removed_place_paired.csv. -->
  <node id="paired" stage="place.compare">
    <param name="methods" value="learned,combined,geometry,thesis,calibrated,calibrated_nb,presence"/>
    <param name="reference" value="geometry"/><param name="pairs" value="learned:combined"/>
    <input port="places" from="learned.places combined.places geometry.places thesis.places calibrated.places calibrated_nb.places presence.places"/></node>
  <node id="paired_removed" stage="place.compare"><param name="prefix" value="removed_"/>
    <param name="methods" value="learned,combined,geometry,thesis,calibrated,calibrated_nb"/>
    <param name="reference" value="geometry"/><param name="pairs" value="learned:combined"/>
    <input port="places" from="learned_removed.places combined_removed.places geometry_removed.places thesis_removed.places calibrated_removed.places calibrated_nb_removed.places"/></node>
</graph>
