<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <!-- Demo vehicles for sumo-gui: the middle of the scenario's start ranges. SUMO drives both with its own rules here; lavqa_sumo's trials command them instead. -->
    <vehicle id="ego" type="ego" depart="0.00" departLane="best" departPos="6.83" departSpeed="18.00">
        <route edges="S2C C2E" />
    </vehicle>
    <vehicle id="obstacle" type="obstacle" depart="0.00" departLane="best" departPos="0.00" departSpeed="13.20">
        <route edges="W2C C2E" />
        <param key="junctionModel.ignoreIDs" value="ego" />
    </vehicle>
</routes>
