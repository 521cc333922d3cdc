# compose.scale10: the mission server, a Fast DDS Discovery Server and 10 agents, each in its own
# container. Shared memory does not cross containers, so every participant uses the UDP-only
# profile and finds the others through the discovery server.
#   SWARM_TOKEN=secret docker-compose -f docker/compose.scale10.yml up --build
# UI and API: http://localhost:8080/ (SWARM_TOKEN is the bearer token for submitting missions;
# SWARM_HTTP_PORT moves the published port, SWARM_HTTP_BIND=0.0.0.0 publishes it beyond localhost).
x-image: &image
  image: quadswarm:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile

x-agent: &agent
  <<: *image
  depends_on:
    discovery:
      condition: service_healthy
  restart: unless-stopped
  healthcheck:
    test: ["CMD-SHELL", "kill -0 1"]
    interval: 10s
    timeout: 3s
    retries: 3

services:
  discovery:
    <<: *image
    command: ["fast-discovery-server", "-i", "0", "-l", "0.0.0.0", "-p", "11811",
              "-x", "swarm_ds@/opt/quadswarm/share/quadswarm/profiles/discovery_server.xml"]
    healthcheck:
      test: ["CMD-SHELL", "kill -0 1"]
      interval: 10s
      timeout: 3s
      retries: 3

  server:
    <<: *image
    command: ["swarm_server", "--bind", "0.0.0.0", "--port", "8080", "--data-dir", "/data",
              "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811",
              "--web-dir", "/opt/quadswarm/share/quadswarm/web"]
    depends_on:
      discovery:
        condition: service_healthy
    ports:
      - "${SWARM_HTTP_BIND:-127.0.0.1}:${SWARM_HTTP_PORT:-8080}:8080"
    volumes:
      - server-data:/data
    environment:
      SWARM_SERVER_TOKEN: ${SWARM_TOKEN:?set SWARM_TOKEN to the API token}
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/api/v1/health"]
      interval: 5s
      timeout: 3s
      retries: 5

  agent0:
    <<: *agent
    command: ["swarm_agent", "--id", "0", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent1:
    <<: *agent
    command: ["swarm_agent", "--id", "1", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent2:
    <<: *agent
    command: ["swarm_agent", "--id", "2", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent3:
    <<: *agent
    command: ["swarm_agent", "--id", "3", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent4:
    <<: *agent
    command: ["swarm_agent", "--id", "4", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent5:
    <<: *agent
    command: ["swarm_agent", "--id", "5", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent6:
    <<: *agent
    command: ["swarm_agent", "--id", "6", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent7:
    <<: *agent
    command: ["swarm_agent", "--id", "7", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent8:
    <<: *agent
    command: ["swarm_agent", "--id", "8", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]
  agent9:
    <<: *agent
    command: ["swarm_agent", "--id", "9", "--domain", "0",
              "--profile", "/opt/quadswarm/share/quadswarm/profiles/udp_only.xml",
              "--discovery-server", "discovery:11811"]

  submit:
    <<: *image
    restart: "no"
    depends_on:
      server:
        condition: service_healthy
      agent0:
        condition: service_started
      agent1:
        condition: service_started
      agent2:
        condition: service_started
      agent3:
        condition: service_started
      agent4:
        condition: service_started
      agent5:
        condition: service_started
      agent6:
        condition: service_started
      agent7:
        condition: service_started
      agent8:
        condition: service_started
      agent9:
        condition: service_started
    environment:
      SWARM_SERVER_TOKEN: ${SWARM_TOKEN:?set SWARM_TOKEN to the API token}
    # Retries until the server answers and every agent of the mission is alive (409 until then):
    # podman-compose starts services without waiting for their dependencies' health.
    command: ["sh", "-c", "for i in $$(seq 90); do curl -fsS -X POST -H 'Content-Type: application/json' -H \"Authorization: Bearer $$SWARM_SERVER_TOKEN\" --data @/opt/quadswarm/share/quadswarm/missions/compose_v10.json http://server:8080/api/v1/missions && exit 0; sleep 1; done; exit 1"]

volumes:
  server-data:
