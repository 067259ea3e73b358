<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <!-- Demo vehicles for sumo-gui: the middle of the scenario's start ranges. SUMO drives both with its own rules here; lavqa_sumo's trials command them instead. -->
    <vehicle id="ego" type="ego" depart="0.00" departLane="best" departPos="6.88" departSpeed="18.00">
        <route edges="S2C C2W" />
    </vehicle>
    <vehicle id="obstacle" type="obstacle" depart="0.00" departLane="best" departPos="0.00" departSpeed="15.84">
        <route edges="N2C C2S" />
        <param key="junctionModel.ignoreIDs" value="ego" />
    </vehicle>
</routes>
