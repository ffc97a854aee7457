<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of dynsim_ros lockstep runs (doc/clock.md, "Lockstep throughput").
  A reliable reader answers a writer's heartbeat at once (default: after 5 ms), and a
  writer answers a reader's acknack at once (default: after 5 ms): a lockstep tick that
  waits for an acknowledgement waits for the network, not for these delays.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="dynsim_lockstep_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="dynsim_lockstep_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
