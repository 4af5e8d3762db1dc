<!-- The pipelines the message and parameter fuzzers run against: the chain (/chain) and the
     composite (/composite), each in its own manager (4 worker threads), both on $(arg input),
     lazy off so that every stage works on every frame. -->
<launch>
  <arg name="input" default="/fuzz/points"/>
  <include file="$(find tabletop_segmentation)/launch/tabletop.launch">
    <arg name="ns" value="chain"/>
    <arg name="input" value="$(arg input)"/>
    <arg name="lazy" value="false"/>
  </include>
  <include file="$(find tabletop_segmentation)/launch/tabletop.launch">
    <arg name="ns" value="composite"/>
    <arg name="composite" value="true"/>
    <arg name="input" value="$(arg input)"/>
    <arg name="lazy" value="false"/>
  </include>
</launch>
