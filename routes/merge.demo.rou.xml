<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <!-- Demo vehicles for sumo-gui: the middle of the scenario's start ranges. SUMO drives both with its own rules here; lavqa_sumo's trials command them instead. -->
    <vehicle id="ego" type="ego" depart="0.00" departLane="best" departPos="10.11" departSpeed="16.67">
        <route edges="WE" />
    </vehicle>
    <vehicle id="obstacle" type="obstacle" depart="0.00" departLane="best" departPos="0.00" departSpeed="15.84">
        <route edges="EW" />
        <param key="junctionModel.ignoreIDs" value="ego" />
    </vehicle>
</routes>
