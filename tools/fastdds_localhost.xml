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
       within tens of milliseconds;
     - discovery of a participant that joins a running graph (a respawned node,
       docs/realtime.md): initial peers 127.0.0.1 mean the participant ids 0..3 only by
       default (maxInitialPeersRange 4), and a graph has eight participants, so a newcomer
       reached the others only through their periodic announcements (every 3 s); here it
       announces itself to ids 0..31, ten times 20 ms apart, and every participant
       re-announces every 0.5 s. Measured with seven busy participants: the newcomer's first
       sample from each of them 0.01 s after its node existed (1.0-1.7 s before). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
      <maxInitialPeersRange>32</maxInitialPeersRange>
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
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><sec>0</sec><nanosec>20000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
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
