<?xml version="1.0" encoding="UTF-8"?>
<!--
  rotor_twin: Fast DDS (2.14) profile that keeps every DDS socket on this machine.

  Applied by rotor_twin.nodes.loopback (see its docstring) together with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps uses this profile as
  written. (With LOCALHOST, rmw_fastrtps 8.4 adds shared memory and a UDPv4 transport without
  interface allow-list to the profile's transports; that one binds 0.0.0.0 and every
  interface address.)

  - Transports: UDPv4 restricted to 127.0.0.1 (interfaceWhiteList) and shared memory; the
    built-in transports (UDPv4 on every interface) are off.
  - Discovery (metatraffic): unicast on 127.0.0.1 only. A unicast metatraffic locator means
    no multicast locator is created, so nothing joins 239.255.0.1.
  - User data: the transports' default locators, i.e. 127.0.0.1 (the allow-list) and shared
    memory (an explicit UDP locator list here would switch shared memory off).
  - Peers: 127.0.0.1, participant ports 0..31 (what LOCALHOST discovery probes too), so nodes
    started with plain ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (ros2 CLI, rviz) still meet
    the twin's nodes.

  To open the twin to a network on purpose, see "Network" in the README.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rotor_twin_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>rotor_twin_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="rotor_twin_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>rotor_twin_loopback_udp</transport_id>
          <transport_id>rotor_twin_shm</transport_id>
        </userTransports>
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
  </profiles>
</dds>
