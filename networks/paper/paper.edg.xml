<?xml version="1.0" encoding="UTF-8"?>
<!-- Edge speeds are the line's speed limits [m/s]: 97 m/s line speed and a
     static temporary speed restriction (TSR) of 75 m/s over km 170-180. -->
<edges>
    <edge id="km000-km170" from="km000" to="km170" numLanes="1" speed="97" allow="rail_fast"/>
    <edge id="tsr170-180"  from="km170" to="km180" numLanes="1" speed="75" allow="rail_fast"/>
    <edge id="km180-km372" from="km180" to="km372" numLanes="1" speed="97" allow="rail_fast"/>
</edges>
