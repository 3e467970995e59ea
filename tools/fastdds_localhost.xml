<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default profile of this project (FASTRTPS_DEFAULT_PROFILES_FILE, tools/env.sh):
     - every participant uses UDPv4 on 127.0.0.1 only (no builtin transports: no socket on
       eth0, no shared-memory segments left behind);
     - 4 MiB socket buffers (the kernel's rmem_max/wmem_max here): with the default 208 KiB a
       step's burst of ~25 messages to the recorder overflowed the receive buffer (netstat:
       "receive buffer errors"), and a reliable writer repairs a loss only at its next
       heartbeat, so some recorded topics fell seconds behind;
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
