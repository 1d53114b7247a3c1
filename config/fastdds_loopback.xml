<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile: DDS traffic on loopback (127.0.0.1) and shared memory only. Fast DDS 2.14
  (the version in the ros-jazzy wheels; schema: .venv/share/fastRTPS_profiles.xsd).

  The suite's tests, benchmarks and the isolated trials (reach-and-grasp, option isolated) set
  FASTDDS_DEFAULT_PROFILES_FILE to this file together with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  (grasp_common.isolation). SYSTEM_DEFAULT matters: with LOCALHOST the rmw adds a UDPv4 transport
  of its own (no interface whitelist) next to this profile's, and the nodes bind sockets on 0.0.0.0;
  with SYSTEM_DEFAULT the rmw leaves the transports and discovery to this profile alone.

  - transports: UDPv4 restricted to the interface 127.0.0.1, and shared memory; Fast DDS's builtin
    transports (UDPv4 on every interface) are off;
  - discovery: unicast to 127.0.0.1 only (initial peers: the participant ports of this domain on
    127.0.0.1, maxInitialPeersRange participants per domain); no multicast locator at all.

  A lab profile for ONE named interface (e.g. the robot network on eth1, 192.168.10.5), to run the
  nodes across machines of that network and nowhere else: copy this file, put the interface's
  address in interfaceWhiteList (<address>192.168.10.5</address>, or <interface>eth1</interface>),
  list the other machines' addresses in initialPeersList (or drop metatrafficUnicastLocatorList and
  initialPeersList to use multicast discovery on that interface), keep 127.0.0.1 in the whitelist
  if nodes on the same machine should use it, and run every node with
  FASTDDS_DEFAULT_PROFILES_FILE=<that file> ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>grasp_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>grasp_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="grasp_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>grasp_loopback_udp</transport_id>
          <transport_id>grasp_shm</transport_id>
        </userTransports>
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
