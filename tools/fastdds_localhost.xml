<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default profile of this project (FASTRTPS_DEFAULT_PROFILES_FILE, tools/env.sh).
     What binds where (measured, docs/results.md "Loopback"): with
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps (Jazzy) appends its own transports
     to this profile's: a shared-memory transport and a UDPv4 transport without an interface
     whitelist, clears the multicast locators and sets 127.0.0.1 as the only initial peer.
     So discovery goes to 127.0.0.1 only, user data between the nodes goes over shared
     memory, and nothing is multicast; the rmw's UDPv4 transport does open send sockets on
     the host's addresses, but a whole ./fly run sends 0 packets on eth0
     (/sys/class/net/eth0/statistics/tx_packets before and after). This profile adds:
     - a UDPv4 transport on 127.0.0.1 with 4 MiB socket buffers (the kernel's
       rmem_max/wmem_max here): with the default 208 KiB a step's burst of ~25 messages to
       the recorder overflowed the receive buffer (netstat: "receive buffer errors"), and a
       reliable writer repairs a loss only at its next heartbeat;
     - writers send a heartbeat every 50 ms (default 3 s), so a lost sample is repaired
       within tens of milliseconds. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="payload_transport_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_loopback</transport_id>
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
