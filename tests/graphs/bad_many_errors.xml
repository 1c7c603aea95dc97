<?xml version="1.0"?>
<graph name="bad">
  <node id="a" stage="test.constant"/>
  <node id="b" stage="test.scale">
    <param name="facter" value="3"/>
    <input port="x" from="a.out"/>
  </node>
  <node id="c" stage="test.scal">
    <input port="x" from="b.y"/>
  </node>
</graph>
