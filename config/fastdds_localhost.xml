<?xml version="1.0" encoding="UTF-8" ?>
<!--
  railpad_sim's Fast DDS profile for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (docs/nodes.md).
  A node started with that range and neither FASTDDS_DEFAULT_PROFILES_FILE nor ROS_STATIC_PEERS
  set points FASTDDS_DEFAULT_PROFILES_FILE here and starts rmw_fastrtps with the range
  SYSTEM_DEFAULT: rmw_fastrtps's own LOCALHOST set-up appends a UDPv4 transport that binds
  0.0.0.0 and sends from every interface, whatever the profile says. This profile is that
  set-up with the UDP transport confined to the loopback interface: shared memory and UDPv4 on
  127.0.0.1 only, discovery by unicast to 127.0.0.1 (up to 32 participants on the host, as
  rmw_fastrtps's LOCALHOST), no multicast.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>railpad_sim_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>railpad_sim_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="railpad_sim_localhost" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>railpad_sim_shm</transport_id>
          <transport_id>railpad_sim_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
