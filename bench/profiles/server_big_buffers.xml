<?xml version="1.0" encoding="UTF-8" ?>
<!-- For swarm_bench_server_ingest (option server-profile): larger shared-memory and UDP receive buffers for the
     server (docs/benchmarks.md "Mission server: ingest at 200 agents"). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>big_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
        <port_queue_capacity>16384</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>big_udp</transport_id>
        <type>UDPv4</type>
        <receiveBufferSize>8388608</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="swarm_participant">
      <rtps>
        <userTransports>
          <transport_id>big_shm</transport_id>
          <transport_id>big_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
