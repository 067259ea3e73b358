<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario IV, permissive left turn at a signal: the ego comes up from S, takes the left-turn bay at X
     and turns left from X2C into C2W across the obstacle coming straight from N2C on its inner lane.
     The background demand is in signalized.demand.rou.xml. -->
<routes>
    <!-- The automated ego vehicle: a mid-size car. Deterministic driver (sigma 0, speedFactor 1). -->
    <vType id="ego" vClass="passenger" guiShape="passenger/sedan" length="4.6" width="1.9" minGap="2.0"
           accel="3.0" decel="4.5" emergencyDecel="9.0" maxSpeed="30.0" color="0,110,255"
           sigma="0" speedFactor="1" speedDev="0"/>
    <!-- The obstacle: a red car that drives its route and does not yield (speed mode set by lavqa_sumo). -->
    <vType id="obstacle" vClass="passenger" guiShape="passenger" length="4.5" width="1.8" minGap="2.0"
           accel="2.6" decel="4.5" emergencyDecel="9.0" maxSpeed="30.0" color="220,30,30"
           sigma="0" speedFactor="1" speedDev="0"/>
    <route id="ego" edges="S2X X2C C2W"/>
    <route id="obstacle" edges="N2C C2X X2S"/>
</routes>
