<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS configuration for agrilocd on the robot (Clearpath Husky onboard PC).

  Install as /etc/agriloc/cyclonedds-robot.xml and point the daemon (and every ROS 2 node
  on the robot that should talk to it, plus `agriloc echo`) at it:
      CYCLONEDDS_URI=file:///etc/agriloc/cyclonedds-robot.xml
  ROS 2 nodes must also use rmw_cyclonedds_cpp (RMW_IMPLEMENTATION=rmw_cyclonedds_cpp) and
  ROS_DOMAIN_ID equal to agriloc's dds.domain_id. Domain Id="any" below lets that id apply.

  CHOOSING THE NETWORK INTERFACE (the one thing you must edit):
    `ip -br addr` lists the interfaces. Use the one that reaches the machines running Nav2 /
    rviz2: the robot's wired LAN (Husky: often eth0/enp3s0, 192.168.131.0/24) or the WiFi
    interface used by an operator laptop (wlan0/wlp2s0).
    * by name:     <NetworkInterface name="eth0"/>
    * by address:  <NetworkInterface address="192.168.131.1"/>   (stable across renames)
    * several:     list several NetworkInterface elements; priority="N" picks the one used
                   for the participant's advertised address (higher wins).
    * everything on this PC only (Nav2 on the same computer): use config/cyclonedds-lo.xml
      (loopback, no multicast) instead of this file.
  If the interface named here is missing at start-up, Cyclone fails to create the domain and
  agrilocd exits with "dds_create_participant(...) failed" naming CYCLONEDDS_URI; systemd
  restarts it (so a late USB/WiFi interface is picked up on the next try).

  MULTICAST: "spdp" uses multicast only for participant discovery and unicast for data,
  which behaves well on WiFi. Set "true" on a wired LAN that forwards multicast, or
  "false" plus the Peers list below where multicast is blocked (many WiFi bridges).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="eth0" priority="default" multicast="default"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <!-- Keep UDP datagrams below the typical MTU path limit: 1081-beam scans
           (about 4.4 kB with header) are fragmented by Cyclone, not by IP. -->
      <MaxMessageSize>1400B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <!-- Without multicast, list the machines to discover (unicast SPDP), e.g. the Nav2
           computer and the operator laptop:
      <Peers>
        <Peer address="192.168.131.10"/>
        <Peer address="192.168.131.20"/>
      </Peers>
      -->
    </Discovery>
    <Internal>
      <!-- Room for bursts of scans + particle clouds: ask for 2 MB, accept what the kernel
           grants (raise net.core.rmem_max to 2097152 to really get it; min="2MB" would make
           start-up fail when the kernel refuses). -->
      <SocketReceiveBufferSize min="default" max="2MB"/>
    </Internal>
    <Tracing>
      <!-- warnings go to stderr, i.e. the daemon's journal -->
      <Verbosity>warning</Verbosity>
      <OutputFile>stderr</OutputFile>
    </Tracing>
  </Domain>
</CycloneDDS>
