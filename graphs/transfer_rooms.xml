<?xml version="1.0"?>
<!-- Train on synthetic rooms, evaluate on labelled rooms a user brings - a ScanNet scans/
     folder or one scan, an S3DIS root, area or room, PCD/PLY clouds with sidecars, or a
     scene list - with the object present and with it taken out (the context is there,
     the object is not), beside the geometric competitors. The reader maps the dataset's
     class and room names (graphs/labels/*.csv: "trash can", "garbagebin" are "trash bin"),
     samples meshes, and says which frame the scan is in; both sides are resampled to one
     spacing, so the sensor's density does not matter. Default: the two NYU Depth v2 frames
     in ../shared/data/nyu and the class they share with the synthetic rooms, chair.
     Two models: the first (train_*) learns from rooms scanned with the objects and answers
     metrics.json; the second (surr_*) learns the surroundings - rooms scanned without
     object_class, positives where one stood, no sample sees one (the clean protocol of
     synthetic_removed.xml) - with the geometric descriptors beside VFH, and answers
     removed_metrics.json. Before 2026-12-24 the first model, trained on 10 walls-style
     rooms, answered both; --set train_styles=walls --set surroundings_rooms=10
     --set surroundings_scan_without= --set removed_feature_set=context trains the second
     model that way, from other node seeds (another balanced draw).
       ctx3d run graphs/transfer_rooms.xml --set test=/data/scannet/scans --set select='scene00*'
         --set object_class='trash bin' --set object_size=0.3 -->
<graph name="transfer_rooms" seed="1">
  <var name="data" value="${graph_dir}/../../shared/data"/>
  <var name="test" value="${data}/nyu" doc="labelled rooms: a dataset folder, a cloud file or folder, or a scene list"/>
  <var name="select" value="*" doc="pattern on scan/room folder names inside a dataset folder"/>
  <var name="glob" value="*.pcd" doc="pattern on file names inside a folder of clouds"/>
  <var name="object_class" value="chair"/>
  <var name="object_size" value="0.5"/>
  <var name="spacing" value="0.02" doc="both sides enter normals and features at this spacing (the synthetic rooms' own)"/>
  <var name="sample_spacing" value="0.01" doc="mesh surfaces are sampled this finely, then resampled to spacing"/>
  <var name="train_rooms" value="10"/>
  <var name="places" value="office,kitchen,bathroom,conference_room,corridor"/>
  <var name="max_train_samples" value="4000"/>
  <var name="train_styles" value="walls,open" doc="placement styles of the synthetic training rooms (scene.synthesize styles): both, so neither style's rules are all the models know"/>
  <var name="surroundings_rooms" value="30" doc="synthetic rooms the second model (removed_metrics.json) learns from (the same seed: the first train_rooms of them have the first model's layouts, scanned without the object)"/>
  <var name="surroundings_scan_without" value="${object_class}" doc="classes those rooms are scanned without (their points apart, as the positives): the model learns where an object stands, not what it looks like"/>
  <var name="removed_feature_set" value="context_geometry" doc="the second model's samples (preprocess.xml feature_set): VFH context with the candidate's geometric descriptors"/>
  <var name="enclosed" value="false" doc="test candidates only inside the scan's outline (scene.candidates enclosed): no cells outside the walls of a room off the axes or of an L-shaped one"/>
  <node id="synth_train" stage="scene.synthesize">
    <param name="rooms" value="${train_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="id_prefix" value="train"/>
    <param name="styles" value="${train_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="synth_surr" stage="scene.synthesize">
    <param name="rooms" value="${surroundings_rooms}"/>
    <param name="places" value="${places}"/>
    <param name="seed" value="1"/>
    <param name="id_prefix" value="surr"/>
    <param name="remove" value="${surroundings_scan_without}"/>
    <param name="removed_points" value="true"/>
    <param name="styles" value="${train_styles}"/>
    <param name="kb" value="${data}/kb"/>
    <param name="write" value="false"/>
  </node>
  <node id="test_read" stage="scene.read">
    <param name="path" value="${test}"/>
    <param name="select" value="${select}"/>
    <param name="glob" value="${glob}"/>
    <param name="sample_spacing" value="${sample_spacing}"/>
    <param name="label_map" value="${graph_dir}/labels/classes.csv"/>
    <param name="place_map" value="${graph_dir}/labels/places.csv"/>
  </node>
  <include file="parts/evaluate_core.xml" pass="object_class object_size spacing max_train_samples enclosed">
    <input name="train_source" from="synth_train.scenes"/>
    <input name="test_source" from="test_read.scenes"/>
  </include>
  <include file="parts/train_core.xml" prefix="surr_" pass="object_class object_size spacing max_train_samples">
    <input name="train_source" from="synth_surr.scenes"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="model_file" value="surroundings_model.ctx3d"/>
  </include>
  <include file="parts/heldout.xml" prefix="removed_" pass="object_class object_size spacing enclosed">
    <input name="test_source" from="test_read.scenes"/>
    <var name="remove_class" value="${object_class}"/>
    <var name="feature_set" value="${removed_feature_set}"/>
    <var name="files_prefix" value="removed_"/>
    <var name="pictures_prefix" value="removed_"/>
    <var name="title" value="rooms with the object removed"/>
    <input name="model_source" from="surr_train.model"/>
    <input name="bins_model" from="surr_bins_fit.model"/>
    <input name="train_candidates" from="surr_train_candidates.candidates"/>
    <input name="train_geometry" from="surr_train_geometry.geometry"/>
  </include>
</graph>
