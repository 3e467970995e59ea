<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS default profile of this project: every participant uses UDPv4 on 127.0.0.1 only
     (no builtin transports, so no socket on eth0 and no shared-memory segments left behind).
     Selected by FASTRTPS_DEFAULT_PROFILES_FILE in tools/env.sh. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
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
    </rtps>
  </participant>
</profiles>
