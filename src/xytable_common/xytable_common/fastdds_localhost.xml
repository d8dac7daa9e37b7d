<?xml version="1.0" encoding="UTF-8" ?>
<!-- The xytable nodes' Fast DDS profile under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
     (xytable_common.transport): the writers' times of fastdds_profile.xml, and a participant
     that talks UDPv4 on the loopback interface only, no shared memory.
     Why: under LOCALHOST rmw_fastrtps gives every participant a shared-memory transport. A new
     process that joins the graph (a ros2 param, lifecycle or topic client, a Foxglove bridge)
     has a shared-memory port, and the first sample one of our writers sends it opens that
     port from Fast DDS's discovery thread, under the participant's lock for sending, and waits
     for the new process to answer the port's health check. Every write of the participant,
     the hardware's encoder sample among them, waited behind it: measured here, the hardware
     stopped sampling for 335 ms while a parameter client came up. UDP opens no such port.
     The reach is LOCALHOST's: loopback only, no multicast, the peers found at 127.0.0.1 among
     the first 32 participant ports (maxInitialPeersRange, as rmw_fastrtps sets it), so ROS
     tools started with LOCALHOST find these nodes and these nodes find them. The transport
     applies with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, which xytable_common.transport
     sets for the node's process (under LOCALHOST rmw_fastrtps replaces the profile's
     transports with its own). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>xytable_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="xytable_participant" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>xytable_udp_loopback</transport_id></userTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="xytable_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
