<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS pinned to the loopback interface, no multicast, unicast discovery
     with the local peer only. Used by every test and by the default development
     configuration, so DDS discovery never leaves this machine.
     On the robot, see config/cyclonedds-robot.xml. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
