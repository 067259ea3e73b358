<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario IV "Should I turn left?" at a signal: every road has a 2 m sidewalk (lane 0, pedestrians
     only) and 50 km/h lanes. Each approach to C has three vehicle lanes: lane 1 right and straight,
     lane 2 straight, lane 3 a dedicated left-turn lane (signalized.con.xml); each exit two. The ego
     comes up from S (S2X, two lanes, then X2C, three) and turns left from the left-turn lane into C2W,
     a permissive left turn across the oncoming traffic from N2C and the crossing of the west arm.
     The north-south road has priority 2, so netconvert's program starts with its green:
     0-28 s north-south green (left turns permissive, "g"; east and west crossings green),
     28-33 s the same without pedestrians, 33-36 s yellow, 36-42 s protected left turns, 42-45 s yellow,
     then the same for east-west (45-90 s). -->
<edges>
    <edge id="S2X" from="S" to="X" numLanes="3" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="X2C" from="X" to="C" numLanes="4" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="C2X" from="C" to="X" numLanes="3" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="X2S" from="X" to="S" numLanes="3" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="N2C" from="N" to="C" numLanes="4" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="C2N" from="C" to="N" numLanes="3" speed="13.89" priority="2" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="E2C" from="E" to="C" numLanes="4" speed="13.89" priority="1" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="C2E" from="C" to="E" numLanes="3" speed="13.89" priority="1" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="W2C" from="W" to="C" numLanes="4" speed="13.89" priority="1" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
    <edge id="C2W" from="C" to="W" numLanes="3" speed="13.89" priority="1" disallow="pedestrian">
        <lane index="0" allow="pedestrian" width="2.0"/>
    </edge>
</edges>
