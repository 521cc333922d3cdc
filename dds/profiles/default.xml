<?xml version="1.0" encoding="UTF-8" ?>
<!-- swarm: default Fast DDS profile. Simple (multicast) discovery, built-in transports
     (UDPv4 + shared memory on one host). Equal to the code defaults; a starting point for
     your own profile. Profile names the agents look up: docs/agents.md "Profiles". -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="swarm_participant">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SIMPLE</discoveryProtocol>
            <!-- a killed agent is forgotten after 3 s (Fast DDS default 20 s) -->
            <leaseDuration><sec>3</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
