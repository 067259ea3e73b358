<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <!-- Demo vehicles for sumo-gui: the middle of the scenario's start ranges. SUMO drives both with its own rules here; lavqa_sumo's trials command them instead. -->
    <vehicle id="ego" type="ego" depart="90.00" departLane="best" departPos="88.00" departSpeed="13.20">
        <route edges="S2X X2C C2W" />
    </vehicle>
    <vehicle id="obstacle" type="obstacle" depart="90.00" departLane="2" departPos="0.00" departSpeed="12.25">
        <route edges="N2C C2X X2S" />
        <param key="junctionModel.ignoreIDs" value="ego" />
    </vehicle>
</routes>
