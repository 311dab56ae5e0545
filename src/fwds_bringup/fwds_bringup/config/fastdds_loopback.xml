<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS 2.14 default participant profile that keeps all DDS traffic on this machine
  (docs/dds_stack.md, "This ROS 2"). scripts/env.sh points FASTRTPS_DEFAULT_PROFILES_FILE
  here and also sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, which is safe on its own; this
  file is the second fence, and the only one if someone runs with SYSTEM_DEFAULT.
  - useBuiltinTransports=false: the builtin UDPv4 transport would bind every interface.
  - UDPv4 whitelisted to 127.0.0.1, plus SHM for the fast path between local processes.
  - Discovery is unicast only: metatraffic on 127.0.0.1 and 127.0.0.1 as the initial peer.
    Naming a unicast metatraffic locator drops the default multicast one (239.255.0.1).
  - maxInitialPeersRange: without multicast, participants find each other only through the
    initial-peer ports of participant ids 0..range-1 (default 4). One process per node means
    more participants than that in one domain, so the range is raised.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>fwds_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>64</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>fwds_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="fwds_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>fwds_shm</transport_id>
          <transport_id>fwds_udpv4_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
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
      </rtps>
    </participant>
  </profiles>
</dds>
