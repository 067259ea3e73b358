<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-18T01:35:01.789447+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="merge.nod.xml"/>
        <edge-files value="merge.edg.xml"/>
    </input>

    <output>
        <output-file value="merge.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
        <junctions.limit-turn-speed value="4.0"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="4.00" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,400.00,0.00" origBoundary="0.00,0.00,400.00,0.00" projParameter="!"/>

    <edge id="EW" from="E" to="W" priority="2">
        <lane id="EW_0" index="0" speed="16.67" length="400.00" shape="400.00,1.60 0.00,1.60">
            <neigh lane="WE_0"/>
        </lane>
    </edge>
    <edge id="WE" from="W" to="E" priority="2">
        <lane id="WE_0" index="0" speed="16.67" length="400.00" shape="0.00,-1.60 400.00,-1.60">
            <neigh lane="EW_0"/>
        </lane>
    </edge>

    <junction id="E" type="dead_end" x="400.00" y="0.00" incLanes="WE_0" intLanes="" shape="400.00,0.00 400.00,-3.20 400.00,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="0.00" incLanes="EW_0" intLanes="" shape="0.00,0.00 0.00,3.20 0.00,0.00"/>

</net>
