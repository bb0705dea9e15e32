<?xml version="1.0"?>
<!-- A made-up arm for the IK tests: a turntable, a prismatic slide, a shoulder, an elbow that
     copies the shoulder (<mimic>, half its angle plus 0.3 rad, its own limits narrower than that: the shoulder may not pass 1.2 rad) and a wrist, so that the tool's
     chain holds a prismatic and a mimic joint. Box links, 5 cm thick. -->
<robot name="slider_arm">
  <link name="base"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.15 0.15 0.1"/></geometry></collision></link>
  <link name="turntable"><collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.1 0.2"/></geometry></collision></link>
  <link name="slide"><collision><origin xyz="0.1 0 0"/><geometry><box size="0.25 0.05 0.05"/></geometry></collision></link>
  <link name="upper"><collision><origin xyz="0 0 0.2"/><geometry><box size="0.05 0.05 0.4"/></geometry></collision></link>
  <link name="fore"><collision><origin xyz="0 0 0.175"/><geometry><box size="0.05 0.05 0.35"/></geometry></collision></link>
  <link name="wrist"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="flange"><collision><origin xyz="0 0 0.02"/><geometry><box size="0.04 0.04 0.04"/></geometry></collision></link>
  <joint name="turn" type="revolute"><parent link="base"/><child link="turntable"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="100" velocity="1.5"/></joint>
  <joint name="slide" type="prismatic"><parent link="turntable"/><child link="slide"/><origin xyz="0 0 0.2"/><axis xyz="1 0 0"/><limit lower="0.0" upper="0.25" effort="200" velocity="0.5"/></joint>
  <joint name="shoulder" type="revolute"><parent link="slide"/><child link="upper"/><origin xyz="0.1 0 0"/><axis xyz="0 1 0"/><limit lower="-1.2" upper="1.6" effort="100" velocity="1.5"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.9" effort="100" velocity="1.5"/><mimic joint="shoulder" multiplier="0.5" offset="0.3"/></joint>
  <joint name="pitch" type="revolute"><parent link="fore"/><child link="wrist"/><origin xyz="0 0 0.35"/><axis xyz="0 1 0"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2.0"/></joint>
  <joint name="roll" type="revolute"><parent link="wrist"/><child link="flange"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3.0" upper="3.0" effort="50" velocity="2.0"/></joint>
</robot>
