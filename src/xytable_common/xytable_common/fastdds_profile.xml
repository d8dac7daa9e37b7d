<?xml version="1.0" encoding="UTF-8" ?>
<!-- The xytable nodes' Fast DDS defaults (xytable_common.transport): a reliable writer
     announces what it holds every 50 ms instead of Fast DDS's 3 s. A reader that lost a
     sample at the transport asks for it again at the writer's next heartbeat, and a writer
     waiting for its readers' acknowledgements (before it is destroyed) hears them then.
     NACKs of a sample within 10 ms of its sending are not answered (Fast DDS's 0 ran a timer
     event, a wake-up of its event thread, for every sample a writer sent: at 1 kHz that
     thread used 2.6 % of a core in the controller, 0.9 % with 10 ms).
     The ROS QoS of every topic still comes from the code (RMW_FASTRTPS_USE_QOS_FROM_XML
     unset). A profile file of the user's own (FASTRTPS_DEFAULT_PROFILES_FILE or
     FASTDDS_DEFAULT_PROFILES_FILE set) is used instead of this one. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="xytable_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
