<?xml version="1.0" encoding="UTF-8"?>
<!-- Each direction's lane names the other as its opposite (<neigh>), so a vehicle can change into the
     lane of oncoming traffic, as when passing a stalled vehicle. -->
<edges>
    <edge id="WE" from="W" to="E" numLanes="1" speed="16.67" priority="2">
        <neigh lane="EW_0"/>
    </edge>
    <edge id="EW" from="E" to="W" numLanes="1" speed="16.67" priority="2">
        <neigh lane="WE_0"/>
    </edge>
</edges>
