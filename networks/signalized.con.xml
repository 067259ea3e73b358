<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane use of Scenario IV: on each approach to C lane 1 turns right or goes straight, lane 2 goes
     straight, lane 3 only turns left; the widening at X feeds the left-turn bay from the inner lane.
     A zebra crossing on every arm of C (signalized with the parallel traffic). -->
<connections>
    <connection from="N2C" to="C2W" fromLane="1" toLane="1"/>
    <connection from="N2C" to="C2X" fromLane="1" toLane="1"/>
    <connection from="N2C" to="C2X" fromLane="2" toLane="2"/>
    <connection from="N2C" to="C2E" fromLane="3" toLane="2"/>
    <connection from="E2C" to="C2N" fromLane="1" toLane="1"/>
    <connection from="E2C" to="C2W" fromLane="1" toLane="1"/>
    <connection from="E2C" to="C2W" fromLane="2" toLane="2"/>
    <connection from="E2C" to="C2X" fromLane="3" toLane="2"/>
    <connection from="X2C" to="C2E" fromLane="1" toLane="1"/>
    <connection from="X2C" to="C2N" fromLane="1" toLane="1"/>
    <connection from="X2C" to="C2N" fromLane="2" toLane="2"/>
    <connection from="X2C" to="C2W" fromLane="3" toLane="2"/>
    <connection from="W2C" to="C2X" fromLane="1" toLane="1"/>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1"/>
    <connection from="W2C" to="C2E" fromLane="2" toLane="2"/>
    <connection from="W2C" to="C2N" fromLane="3" toLane="2"/>
    <connection from="S2X" to="X2C" fromLane="1" toLane="1"/>
    <connection from="S2X" to="X2C" fromLane="2" toLane="2"/>
    <connection from="S2X" to="X2C" fromLane="2" toLane="3"/>
    <connection from="C2X" to="X2S" fromLane="1" toLane="1"/>
    <connection from="C2X" to="X2S" fromLane="2" toLane="2"/>
    <crossing node="C" edges="N2C C2N" priority="true"/>
    <crossing node="C" edges="E2C C2E" priority="true"/>
    <crossing node="C" edges="X2C C2X" priority="true"/>
    <crossing node="C" edges="W2C C2W" priority="true"/>
</connections>
