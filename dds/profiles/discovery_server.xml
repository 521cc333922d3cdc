<?xml version="1.0" encoding="UTF-8" ?>
<!-- swarm: the Fast DDS Discovery Server's own profile (docs/deployment.md "Discovery Server"):
       fast-discovery-server -i 0 -l IP -p 11811 -x swarm_ds@discovery_server.xml
     A short lease (2 s, announced every 0.5 s; Fast DDS's default is 20 s): when the server
     dies, its clients drop it within about 2 s. A server restarted with the same id has the
     same GUID prefix; had the clients kept their state of the dead one, they would discard
     what the new process sends (its sequence numbers and counters start again from 1, below
     the ones they last saw), and a participant that joins after the restart would never be
     relayed to them. Dropped, the old server's state is gone and the clients register with
     the new one afresh. So: restart a discovery server no sooner than 2 s after it died (a
     supervisor's restart delay of 5 s). -i, -l and -p override this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="swarm_ds">
      <rtps>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <leaseDuration><sec>2</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
