<?xml version="1.0" encoding="UTF-8"?>
<!-- A four-arm priority intersection C with 100 m arms (110 m to the south, where the ego starts) and 10 m corner radius (a turn of about 2 s). -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority" radius="10.0"/>
    <node id="N" x="0.0" y="100.0" type="priority"/>
    <node id="S" x="0.0" y="-110.0" type="priority"/>
    <node id="E" x="100.0" y="0.0" type="priority"/>
    <node id="W" x="-100.0" y="0.0" type="priority"/>
</nodes>
