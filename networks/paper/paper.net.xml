<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T15:22:33.774423+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="paper.nod.xml"/>
        <edge-files value="paper.edg.xml"/>
    </input>

    <output>
        <output-file value="paper.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
    </junctions>

    <report>
        <no-warnings value="false"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,372000.00,0.00" origBoundary="0.00,0.00,372000.00,0.00" projParameter="!"/>

    <edge id="km000-km170" from="km000" to="km170" priority="-1">
        <lane id="km000-km170_0" index="0" allow="rail_fast" speed="97.00" length="170000.00" shape="0.00,-1.60 170000.00,-1.60"/>
    </edge>
    <edge id="km180-km372" from="km180" to="km372" priority="-1">
        <lane id="km180-km372_0" index="0" allow="rail_fast" speed="97.00" length="192000.00" shape="180000.00,-1.60 372000.00,-1.60"/>
    </edge>
    <edge id="tsr170-180" from="km170" to="km180" priority="-1">
        <lane id="tsr170-180_0" index="0" allow="rail_fast" speed="75.00" length="10000.00" shape="170000.00,-1.60 180000.00,-1.60"/>
    </edge>

    <junction id="km000" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-3.20"/>
    <junction id="km170" type="priority" x="170000.00" y="0.00" incLanes="km000-km170_0" intLanes="" shape="170000.00,0.00 170000.00,-3.20 170000.00,0.00">
        <request index="0" response="0" foes="0"/>
    </junction>
    <junction id="km180" type="priority" x="180000.00" y="0.00" incLanes="tsr170-180_0" intLanes="" shape="180000.00,0.00 180000.00,-3.20 180000.00,0.00">
        <request index="0" response="0" foes="0"/>
    </junction>
    <junction id="km372" type="dead_end" x="372000.00" y="0.00" incLanes="km180-km372_0" intLanes="" shape="372000.00,-3.20 372000.00,0.00"/>

    <connection from="km000-km170" to="tsr170-180" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="tsr170-180" to="km180-km372" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
