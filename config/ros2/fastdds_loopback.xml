<?xml version="1.0" encoding="UTF-8"?>
<!--
  The ROS 2 nodes' DDS participant when discovery is localhost-only (the default):
  what rmw_fastrtps does for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (no multicast,
  participants found by unicast to 127.0.0.1, shared memory for data), except that its
  UDPv4 transport is bound to 127.0.0.1 instead of every interface. Applied by
  outputs/ros2/environment.py (node_environment), which then sets the range to
  SYSTEM_DEFAULT: under LOCALHOST rmw_fastrtps appends a UDPv4 transport of its own,
  bound to 0.0.0.0. Fast DDS 3.x element names (resources/xsd/fastdds_profiles.xsd).
  A participant announces itself every 0.5 s instead of Fast DDS's 3 s: a new node learns
  of a running one at that one's next announcement (measured: 0.06-2.5 s at 3 s, 0.06-0.85 s
  at 0.5 s), so the project's nodes find each other within a second even under load.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>er50_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <!-- participants on this host found at start: rmw_fastrtps's LOCALHOST value -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>er50_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="er50_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <!-- a unicast locator and no multicast one: no multicast socket is opened -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>er50_udpv4_loopback</transport_id>
          <transport_id>er50_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
