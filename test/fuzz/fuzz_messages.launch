<!-- The long message fuzz run (scripts/fuzz_messages N SEED): the pipelines and the fuzzer, which
     prints its report and ends the launch. -->
<launch>
  <arg name="messages" default="100000"/>
  <arg name="seed" default="1"/>
  <arg name="first" default="0"/>
  <arg name="rss_csv" default=""/>  <!-- "": none; else each manager's RSS every rss_every messages -->
  <arg name="rss_every" default="100"/>  <!-- 100 samples per tenth of a 100k run: a tenth's median does not hinge on what was in flight at a few samples -->
  <include file="$(find tabletop_segmentation)/test/fuzz/pipelines.launch"/>
  <node pkg="tabletop_segmentation" type="tabletop_fuzz_messages" name="fuzz_messages" output="screen" required="true">
    <param name="messages" value="$(arg messages)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="first" value="$(arg first)"/>
    <param name="rss_csv" value="$(arg rss_csv)"/>
    <param name="rss_every" value="$(arg rss_every)"/>
  </node>
</launch>
