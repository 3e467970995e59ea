<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the nodes on separate hosts (./fly --hosts netns; set by
     payload_bringup/netns.py together with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET).
     Inside the run's network namespaces the only networks are lo and the bridge
     (198.18.0.0/24), so the subnet is the bridge. This profile makes DDS UDP only:
     useBuiltinTransports=false and one UDPv4 transport, no shared-memory transport; with
     SUBNET, rmw_fastrtps (Jazzy) leaves the profile's transports as they are (in LOCALHOST
     mode it would append a shared-memory transport). What was measured (docs/netns.md): no
     node maps any Fast DDS segment of /dev/shm, every node's traffic is UDP on pl0/lo.
     Same socket buffers and heartbeat period as tools/fastdds_localhost.xml. Discovery is
     the standard SPDP multicast (239.255.0.1) on the bridge: each host has a multicast
     route on pl0, and the bridge floods it to every host of the run and nowhere else. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_hosts</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="payload_transport_hosts" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_hosts</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <sendSocketBufferSize>4194304</sendSocketBufferSize>
      <listenSocketBufferSize>4194304</listenSocketBufferSize>
    </rtps>
  </participant>
  <data_writer profile_name="payload_transport_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
