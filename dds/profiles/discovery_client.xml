<?xml version="1.0" encoding="UTF-8" ?>
<!-- swarm: Discovery Server client template (multi-host, containers, no multicast).
     Start the server with   fastdds discovery -i 0 -l 127.0.0.1 -p 11811
     and edit the address/port below. The prefix is the one `fastdds discovery -i 0` uses
     (44.53.<id>.5f.45.50.52.4f.53.49.4d.41 for server id <id>). The same is available
     without XML: the agent flag discovery-server HOST:PORT (and discovery-server-id). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="swarm_participant">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator>
                    <udpv4>
                      <address>127.0.0.1</address>
                      <port>11811</port>
                    </udpv4>
                  </locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration><sec>3</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
