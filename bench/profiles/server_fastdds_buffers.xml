<?xml version="1.0" encoding="UTF-8" ?>
<!-- For swarm_bench_server_ingest (option server-profile): the server with Fast DDS's default receive buffers (a
     shared-memory port queue of 512 messages, the kernel's default UDP receive buffer) instead of its own (16384
     messages, 4 MiB), for the side-by-side comparison in docs/benchmarks.md "Mission server: ingest at 200 agents".
     The same two transports as Fast DDS's builtin pair. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>shm_512</transport_id>
        <type>SHM</type>
        <port_queue_capacity>512</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="swarm_participant">
      <rtps>
        <userTransports>
          <transport_id>shm_512</transport_id>
          <transport_id>udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
