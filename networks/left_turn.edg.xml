<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario III "Should I turn left?": the south-north road is the main road (priority 2); the ego comes
     up from S and turns left into C2W across the path of the obstacle coming straight down from N. -->
<edges>
    <edge id="S2C" from="S" to="C" numLanes="1" speed="19.44" priority="2"/>
    <edge id="C2S" from="C" to="S" numLanes="1" speed="16.67" priority="2"/>
    <edge id="N2C" from="N" to="C" numLanes="1" speed="16.67" priority="2"/>
    <edge id="C2N" from="C" to="N" numLanes="1" speed="16.67" priority="2"/>
    <edge id="W2C" from="W" to="C" numLanes="1" speed="13.89" priority="1"/>
    <edge id="C2W" from="C" to="W" numLanes="1" speed="13.89" priority="1"/>
    <edge id="E2C" from="E" to="C" numLanes="1" speed="13.89" priority="1"/>
    <edge id="C2E" from="C" to="E" numLanes="1" speed="13.89" priority="1"/>
</edges>
