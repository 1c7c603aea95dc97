<?xml version="1.0"?>
<!-- The example stages and the out-of-tree one in one graph: 3 numbers, scaled, offset, summed. -->
<graph name="out_of_tree">
  <node id="n" stage="example.numbers"><param name="count" value="3"/></node>
  <node id="a" stage="hello.offset"><param name="by" value="0.25"/><input port="x" from="n.numbers"/></node>
  <node id="sum" stage="example.sum"><input port="x" from="a.y"/></node>
</graph>
