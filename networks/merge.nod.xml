<?xml version="1.0" encoding="UTF-8"?>
<!-- Scenario I "Should I merge?": a straight two-lane, two-way road (one lane each way), 400 m. -->
<nodes>
    <node id="W" x="0.0" y="0.0" type="priority"/>
    <node id="E" x="400.0" y="0.0" type="priority"/>
</nodes>
