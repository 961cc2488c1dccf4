<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper line: a straight, level double-track-free single line, 372 km.
     Node ids are kilometre posts; x is the line position in metres.
     Edit here (or in netedit) and rebuild with: sumo-rail net build networks/paper -->
<nodes>
    <node id="km000" x="0"      y="0" z="0"/>
    <node id="km170" x="170000" y="0" z="0"/>
    <node id="km180" x="180000" y="0" z="0"/>
    <node id="km372" x="372000" y="0" z="0"/>
</nodes>
