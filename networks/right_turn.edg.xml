<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario II "Should I turn right?": the west-east road is the main road (priority 2); the ego comes
     up the minor south arm and turns right into C2E, the lane that crossing traffic from its left (W2C)
     drives into. -->
<edges>
    <edge id="W2C" from="W" to="C" numLanes="1" speed="13.89" priority="2"/>
    <edge id="C2W" from="C" to="W" numLanes="1" speed="13.89" priority="2"/>
    <edge id="E2C" from="E" to="C" numLanes="1" speed="13.89" priority="2"/>
    <edge id="C2E" from="C" to="E" numLanes="1" speed="13.89" priority="2"/>
    <edge id="S2C" from="S" to="C" numLanes="1" speed="19.44" priority="1"/>
    <edge id="C2S" from="C" to="S" numLanes="1" speed="16.67" priority="1"/>
    <edge id="N2C" from="N" to="C" numLanes="1" speed="13.89" priority="1"/>
    <edge id="C2N" from="C" to="N" numLanes="1" speed="13.89" priority="1"/>
</edges>
