<?xml version="1.0" encoding="UTF-8"?>
<nodes>
    <node id="main_start" x="-1000.00" y="0.00" type="priority"/>
    <node id="merge_start" x="0.00" y="0.00" type="priority"/>
    <node id="merge_end" x="500.00" y="0.00" type="priority"/>
    <node id="main_end" x="2500.00" y="0.00" type="priority"/>
    <node id="ramp_start" x="-200.00" y="39.60" type="priority"/>
</nodes>
