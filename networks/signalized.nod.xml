<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario IV, a signalized urban crossing: a four-arm traffic-light junction C with 150 m arms; the
     south arm (where the ego comes from) is 170 m long with an intermediate node X 60 m before C, where
     the approach widens from two lanes to three (the left-turn bay), as imported networks have it.
     netconvert generates the signal program (static, 90 s cycle, see signalized.edg.xml). -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="traffic_light"/>
    <node id="N" x="0.0" y="150.0" type="priority"/>
    <node id="X" x="0.0" y="-60.0" type="priority"/>
    <node id="S" x="0.0" y="-170.0" type="priority"/>
    <node id="E" x="150.0" y="0.0" type="priority"/>
    <node id="W" x="-150.0" y="0.0" type="priority"/>
</nodes>
