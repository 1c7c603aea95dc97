<graph name="missing_input" doc="A reader whose file does not exist: ctx3d validate must say so, not 'valid'.">
  <node id="read" stage="scene.read">
    <param name="path" value="${graph_dir}/no_such_scene.pcd"/>
  </node>
</graph>
