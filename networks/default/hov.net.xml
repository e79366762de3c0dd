<?xml version="1.0" encoding="UTF-8"?>

<!-- built by sumo-hov from hov.nod.xml, hov.edg.xml, hov.con.xml with netconvert -->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-1000.00,0.00,2500.00,39.60" origBoundary="-1000.00,0.00,2500.00,39.60" projParameter="!"/>

    <edge id="down" from="merge_end" to="main_end" priority="2" length="2000.00">
        <lane id="down_0" index="0" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="2000.00" shape="504.00,-8.00 2500.00,-8.00"/>
        <lane id="down_1" index="1" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="2000.00" shape="504.00,-4.80 2500.00,-4.80"/>
        <lane id="down_2" index="2" allow="custom1" speed="70.00" length="2000.00" shape="504.00,-1.60 2500.00,-1.60"/>
    </edge>
    <edge id="merge" from="merge_start" to="merge_end" priority="2" length="500.00">
        <lane id="merge_0" index="0" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="500.00" shape="1.50,-11.20 496.00,-11.20"/>
        <lane id="merge_1" index="1" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="500.00" shape="1.50,-8.00 496.00,-8.00"/>
        <lane id="merge_2" index="2" allow="custom1" speed="70.00" length="500.00" shape="1.50,-4.80 496.00,-4.80"/>
        <lane id="merge_3" index="3" allow="custom1" speed="70.00" length="500.00" shape="1.50,-1.60 496.00,-1.60"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="merge_start" priority="2" length="200.00">
        <lane id="ramp_0" index="0" allow="custom1" speed="70.00" length="200.00" shape="-200.31,38.03 -17.64,1.86"/>
    </edge>
    <edge id="up" from="main_start" to="merge_start" priority="2" length="1000.00">
        <lane id="up_0" index="0" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="1000.00" shape="-1000.00,-8.00 -17.98,-8.00"/>
        <lane id="up_1" index="1" allow="passenger bus coach delivery truck trailer motorcycle evehicle" speed="33.33" length="1000.00" shape="-1000.00,-4.80 -17.98,-4.80"/>
        <lane id="up_2" index="2" allow="custom1" speed="70.00" length="1000.00" shape="-1000.00,-1.60 -17.98,-1.60"/>
    </edge>

    <junction id="main_end" type="dead_end" x="2500.00" y="0.00" incLanes="down_0 down_1 down_2" intLanes="" shape="2500.00,-9.60 2500.00,0.00"/>
    <junction id="main_start" type="dead_end" x="-1000.00" y="0.00" incLanes="" intLanes="" shape="-1000.00,0.00 -1000.00,-9.60"/>
    <junction id="merge_end" type="priority" x="500.00" y="0.00" incLanes="merge_0 merge_1 merge_2 merge_3" intLanes="" shape="504.00,0.00 504.00,-9.60 500.97,-10.43 499.03,-11.97 497.79,-12.56 496.00,-12.80 496.00,0.00">
        <request index="0" response="000" foes="000"/>
        <request index="1" response="000" foes="000"/>
        <request index="2" response="000" foes="000"/>
    </junction>
    <junction id="merge_start" type="priority" x="0.00" y="0.00" incLanes="up_0 up_1 up_2 ramp_0" intLanes="" shape="1.50,0.00 1.50,-12.80 -2.68,-12.56 -5.74,-11.97 -10.73,-10.43 -13.79,-9.84 -17.98,-9.60 -17.98,0.00 -17.95,0.29 -17.33,3.43 -13.34,2.53 -10.40,1.72 -7.98,1.02 -5.55,0.48 -2.56,0.13">
        <request index="0" response="0000" foes="0000"/>
        <request index="1" response="0000" foes="0000"/>
        <request index="2" response="0000" foes="0000"/>
        <request index="3" response="0000" foes="0000"/>
    </junction>
    <junction id="ramp_start" type="dead_end" x="-200.00" y="39.60" incLanes="" intLanes="" shape="-200.00,39.60 -200.62,36.46"/>

    <connection from="merge" to="down" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="merge" to="down" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="merge" to="down" fromLane="2" toLane="2" dir="s" state="M"/>
    <connection from="ramp" to="merge" fromLane="0" toLane="3" dir="s" state="M"/>
    <connection from="up" to="merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="up" to="merge" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from="up" to="merge" fromLane="2" toLane="2" dir="s" state="M"/>

</net>
