<?xml version="1.0"?>
<!-- The example stages (plugins/example), the graph of docs/writing-a-stage.md:
     numbers -> scale (mapped over every number) -> sum (gathers them) -> sum.txt -->
<graph name="example" seed="1">
  <var name="count" value="5"/>
  <var name="factor" value="3"/>
  <node id="numbers" stage="example.numbers">
    <param name="count" value="${count}"/>
  </node>
  <node id="scaled" stage="example.scale">
    <param name="factor" value="${factor}"/>
    <input port="x" from="numbers.numbers"/>
  </node>
  <node id="total" stage="example.sum">
    <input port="x" from="scaled.y"/>
  </node>
</graph>
