<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="up" from="main_start" to="merge_start" numLanes="3" speed="33.33" length="1000.00" priority="2">
        <lane index="0" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="1" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="2" allow="custom1" speed="70.00"/>
    </edge>
    <edge id="merge" from="merge_start" to="merge_end" numLanes="4" speed="33.33" length="500.00" priority="2">
        <lane index="0" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="1" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="2" allow="custom1" speed="70.00"/>
        <lane index="3" allow="custom1" speed="70.00"/>
    </edge>
    <edge id="down" from="merge_end" to="main_end" numLanes="3" speed="33.33" length="2000.00" priority="2">
        <lane index="0" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="1" allow="passenger truck bus delivery motorcycle evehicle trailer coach"/>
        <lane index="2" allow="custom1" speed="70.00"/>
    </edge>
    <edge id="ramp" from="ramp_start" to="merge_start" numLanes="1" speed="33.33" length="200.00" priority="2">
        <lane index="0" allow="custom1" speed="70.00"/>
    </edge>
</edges>
