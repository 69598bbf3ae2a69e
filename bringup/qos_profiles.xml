<?xml version="1.0" encoding="UTF-8"?>
<!--
  magpie's named QoS profiles and discovery settings, tuned for WiFi between MAVs.
  Every setting and its reason: docs/qos.md. Components refer to profiles by name only:
    sensor   best-effort, keep-last 1, volatile       camera, IMU, odometry within a process
    state    best-effort, keep-last 1 per key,        AgentState over WiFi
             deadline, lifespan, liveliness lease
    command  reliable, keep-last 10, volatile,        references, commands
             heartbeat 100 ms
    latched  reliable, transient-local, keep-last 1   configuration, mission status
    mission_command  reliable, transient-local,       operators' commands to the team
             keep-last 32, heartbeat 100 ms
  Participant profiles (container key participant_profile):
    magpie_participant            multicast SPDP discovery (default)
    magpie_participant_unicast    unicast initial peers (networks that drop multicast)
    magpie_participant_client     Discovery Server client (fast-discovery-server -i 0)
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Shared memory between processes on one host: the 512 KB default segment makes a
           1 MB image take ~11 ms and a 9.4 MB one never arrive best-effort; 32 MB holds a
           2048x1536 RGB frame (9.4 MB) with room for three in flight. -->
      <!-- maxInitialPeersRange: an initial peer without a port is announced to on the ports of
           participant ids 0 .. range-1; Fast DDS's 4 leaves a 5th and 6th participant of one
           host unaware of each other (test UnicastDiscovery). 32 covers a MAV's container,
           the tools and a simulated team on one machine. -->
      <transport_descriptor>
        <transport_id>magpie_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <!-- Socket buffers of 4 MB instead of the kernel's default (212 KB): a 1024x768 RGB image
           is 37 fragments of 64 KB sent in one burst, and with 212 KB a receiver lost most of
           them (the network-namespace mission, where the simulator's camera crosses UDP: 1-4
           images/s of 10 reached a container). The kernel caps them at net.core.rmem_max and
           wmem_max. -->
      <transport_descriptor>
        <transport_id>magpie_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="magpie_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>magpie_shm</transport_id>
          <transport_id>magpie_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- A MAV that is gone is noticed in 4 s, not the 20 s default. -->
            <leaseDuration><sec>4</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <participant profile_name="magpie_participant_unicast">
      <rtps>
        <userTransports>
          <transport_id>magpie_shm</transport_id>
          <transport_id>magpie_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>4</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
          <!-- Edit to the other MAVs' addresses (or set FASTDDS_ENVIRONMENT_FILE). -->
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <participant profile_name="magpie_participant_client">
      <rtps>
        <userTransports>
          <transport_id>magpie_shm</transport_id>
          <transport_id>magpie_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <!-- fast-discovery-server -i 0 -l <address> -p 11811 -->
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration><sec>4</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- In-process simulation (magpie_mission): every participant lives in one process whose
         lockstep executor may keep a core busy for a long time; a wall-clock lease of a few
         seconds would expire under load (seen: all matches dropped ~20 s into a mission on a
         loaded 2-core machine) although nobody left. -->
    <participant profile_name="magpie_participant_inprocess">
      <rtps>
        <userTransports>
          <transport_id>magpie_shm</transport_id>
          <transport_id>magpie_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>DURATION_INFINITY</sec></leaseDuration>
            <leaseAnnouncement><sec>5</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- sensor: newest sample only; a lost one is replaced by the next. -->
    <data_writer profile_name="sensor">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="sensor">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- state: one instance per agent (keyed), newest only; an agent silent for 0.5 s misses its
         deadline, a sample older than 1 s is dropped (never steer on stale positions), and a
         writer that has not written for 2 s is declared not alive. MANUAL_BY_TOPIC, not
         AUTOMATIC: only a sample proves the agent alive (AUTOMATIC only proves the process is),
         and no periodic WLP messages are sent. Fast DDS 2.9 deadlocks when two participants
         in one process assert AUTOMATIC liveliness at the same instant (each WLP timer holds
         its own mutex and delivers intra-process to the other's WLP reader: seen in
         magpie_mission, docs/qos.md). -->
    <data_writer profile_name="state">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <lifespan><duration><sec>1</sec><nanosec>0</nanosec></duration></lifespan>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>2</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
    </data_writer>
    <data_reader profile_name="state">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
        <lifespan><duration><sec>1</sec><nanosec>0</nanosec></duration></lifespan>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>2</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
      </qos>
    </data_reader>

    <!-- command: every sample matters; a lost one is repaired within ~100 ms, not 3 s. -->
    <data_writer profile_name="command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>10000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>5000000</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>5000000</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>

    <!-- latched: late joiners get the last sample (configuration, mission status). -->
    <data_writer profile_name="latched">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="latched">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- mission_command: operators' commands. Reliable and repaired within ~100 ms like
         "command"; transient-local with 32 kept, so an agent that (re)joins late acts on the
         commands it missed, in order (the agents drop repeats by issuer/sequence/stamp). -->
    <data_writer profile_name="mission_command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>10000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>5000000</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="mission_command">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>5000000</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
