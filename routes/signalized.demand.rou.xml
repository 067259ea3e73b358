<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario IV's background demand, driven by SUMO's own models and the signal (lavqa_sumo never commands
     these). Rates were set before any trial ran, as an urban arterial at moderate load: 360 veh/h on
     each through lane, 108 veh/h for each turn, 36 bicycles/h on the oncoming approach, 36 pedestrians/h
     each way on every crossing; all random (probability per second, SUMO's seed is the trial's), so
     every trial meets its own traffic. Two choices keep the study about the conflict it asks about:
     drivers keep their lane unless their route needs a change (lcSpeedGain 0, so nobody queues into
     the obstacle's inner lane), and no background vehicle turns left from the ego's approach (its
     left-turn bay stays free, since the ego's plan is recorded in free flow). -->
<routes>
    <vType id="car" vClass="passenger" length="4.5" width="1.8" minGap="2.5" accel="2.6" decel="4.5"
           emergencyDecel="9.0" sigma="0.5" lcSpeedGain="0" lcKeepRight="0" color="180,180,180"/>
    <vType id="bike" vClass="bicycle" length="1.6" width="0.65" minGap="0.5" accel="1.2" decel="3.0"
           emergencyDecel="7.0" maxSpeed="5.5" sigma="0.5" lcSpeedGain="0" lcKeepRight="0" color="255,190,0"/>
    <vType id="walker" vClass="pedestrian" length="0.25" width="0.6" speed="1.3" color="255,0,255"/>

    <!-- from the north (oncoming for the ego): through on lane 1, right, left; bicycles -->
    <flow id="n_through" type="car" begin="0" end="3600" probability="0.1" from="N2C" to="C2X" departLane="1" departSpeed="max"/>
    <flow id="n_right" type="car" begin="0" end="3600" probability="0.03" from="N2C" to="C2W" departLane="1" departSpeed="max"/>
    <flow id="n_left" type="car" begin="0" end="3600" probability="0.03" from="N2C" to="C2E" departLane="3" departSpeed="max"/>
    <flow id="n_bike" type="bike" begin="0" end="3600" probability="0.01" from="N2C" to="C2X" departLane="1" departSpeed="max"/>
    <!-- from the south (the ego's approach): through and right only -->
    <flow id="s_through" type="car" begin="0" end="3600" probability="0.1" from="S2X" to="C2N" departLane="1" departSpeed="max"/>
    <flow id="s_right" type="car" begin="0" end="3600" probability="0.03" from="S2X" to="C2E" departLane="1" departSpeed="max"/>
    <!-- from the east and the west -->
    <flow id="e_through" type="car" begin="0" end="3600" probability="0.1" from="E2C" to="C2W" departLane="2" departSpeed="max"/>
    <flow id="e_right" type="car" begin="0" end="3600" probability="0.03" from="E2C" to="C2N" departLane="1" departSpeed="max"/>
    <flow id="e_left" type="car" begin="0" end="3600" probability="0.03" from="E2C" to="C2X" departLane="3" departSpeed="max"/>
    <flow id="w_through" type="car" begin="0" end="3600" probability="0.1" from="W2C" to="C2E" departLane="2" departSpeed="max"/>
    <flow id="w_right" type="car" begin="0" end="3600" probability="0.03" from="W2C" to="C2X" departLane="1" departSpeed="max"/>
    <flow id="w_left" type="car" begin="0" end="3600" probability="0.03" from="W2C" to="C2N" departLane="3" departSpeed="max"/>

    <!-- pedestrians across every arm of C, both ways; those on the west arm cross the ego's exit -->
    <personFlow id="ped_west_ns" type="walker" begin="0" end="3600" probability="0.01"><walk from="N2C" to="C2X"/></personFlow>
    <personFlow id="ped_west_sn" type="walker" begin="0" end="3600" probability="0.01"><walk from="X2C" to="C2N" departPos="50"/></personFlow>
    <personFlow id="ped_east_ns" type="walker" begin="0" end="3600" probability="0.01"><walk from="C2N" to="X2C"/></personFlow>
    <personFlow id="ped_east_sn" type="walker" begin="0" end="3600" probability="0.01"><walk from="C2X" to="N2C"/></personFlow>
    <personFlow id="ped_north_we" type="walker" begin="0" end="3600" probability="0.01"><walk from="W2C" to="C2E"/></personFlow>
    <personFlow id="ped_north_ew" type="walker" begin="0" end="3600" probability="0.01"><walk from="E2C" to="C2W"/></personFlow>
    <personFlow id="ped_south_we" type="walker" begin="0" end="3600" probability="0.01"><walk from="C2W" to="E2C"/></personFlow>
    <personFlow id="ped_south_ew" type="walker" begin="0" end="3600" probability="0.01"><walk from="C2E" to="W2C"/></personFlow>
</routes>
