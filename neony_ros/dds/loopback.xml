<?xml version="1.0" encoding="UTF-8" ?>
<!--
  neony_ros's Fast DDS profile: every DDS socket of the project's processes on 127.0.0.1.

  neony_ros.rosenv.apply_ros_defaults points FASTRTPS_DEFAULT_PROFILES_FILE here unless the
  user set a profile of their own or asked for the network (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET);
  docs/known-issues.md says why ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST alone is not enough
  and how to open a graph to several machines.

  - one UDPv4 transport restricted to the loopback interface, plus shared memory; the builtin
    transports (UDP on every interface) off;
  - discovery by unicast to 127.0.0.1 only (initial peers), no multicast locator, for up to
    maxInitialPeersRange participants per domain (a run's graph, its probes and a viewer);
  - user data by shared memory between processes, else UDP on 127.0.0.1: no user-data locator
    list is set, so each transport announces its own (with only a UDP locator listed, every
    sample went by UDP, and a loaded 2-core machine dropped some: 3 of 12 short runs lost
    /neony/motion_result or /decision/inputs samples that reliability had not repaired by the
    run's end);
  - discovery announcements every 50 ms for the first second, then every 200 ms (the defaults,
    100 ms x 5 then 3 s, let a participant that missed the first ones wait 2.5 s under load). A
    new participant learns of the older ones from their periodic announcements: with a period
    of 1 s, the nodes a launcher released waited up to a second to see its probe, and the
    experimenter (released after them) to see them; 200 ms took the start-up of a recorded run
    from a median of 3.6 s to 2.65 s (bench/startup.py, 8 runs each, same code), at no
    CPU seen in a run's node CPU seconds.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>neony_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>neony_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="neony_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>neony_udp_loopback</transport_id>
          <transport_id>neony_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
