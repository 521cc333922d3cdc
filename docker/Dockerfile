# One image for the mission server, the agents and the Fast DDS discovery server.
#   docker build -f docker/Dockerfile -t quadswarm .        (from the repository root)
#   scripts/containers.sh build                             (Docker, or podman where no engine runs)
# Stages: `build` (a clean Debian 12 set up by the project's own scripts/setup.sh: the proof
# that set-up installs everything building needs), `test` (the test set-up on top, then the
# unit tests inside that clean container) and `runtime` (the default: binaries, shared
# libraries and a non-root user; no compilers, headers or Node.js).
#
# The npm registry may sit behind a TLS-inspecting proxy whose CA a fresh Debian lacks: pass
# the host's bundle as the build secret `ca` (`--secret id=ca,src=/etc/ssl/certs/ca-certificates.crt`)
# and npm trusts it in the steps that may run npm (set-up, and the UI build, which runs `npm ci`
# again when the copied package-lock.json is newer than node_modules); it is never stored in a
# layer.
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# Set-up first, from the files it reads, so that a source change does not repeat it. npm's
# download cache is a build cache (not a layer), like ccache below.
COPY scripts/setup.sh scripts/setup_web.sh scripts/
COPY web/package.json web/package-lock.json web/
RUN --mount=type=secret,id=ca --mount=type=cache,target=/root/.npm \
    if [ -s /run/secrets/ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca; fi \
 && bash scripts/setup.sh build \
 && rm -rf /var/lib/apt/lists/*
# ccache in a build cache (not a layer): a rebuild after a source change, or from another
# clone of the same sources, compiles only what changed.
RUN apt-get update && apt-get install -y --no-install-recommends ccache && rm -rf /var/lib/apt/lists/*
ENV CCACHE_DIR=/ccache
# What the build reads, and nothing else: an edit of the docs or the tests does not rebuild.
COPY CMakeLists.txt ./
COPY cmake cmake
COPY core core
COPY idl idl
COPY util util
COPY sim sim
COPY dds dds
COPY agent agent
COPY mission_server mission_server
COPY web web
COPY missions missions
COPY docs/mission.schema.json docs/openapi.json docs/
RUN --mount=type=cache,target=/ccache --mount=type=cache,target=/root/.npm --mount=type=secret,id=ca \
    if [ -s /run/secrets/ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca; fi \
 && cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
      -DSWARM_BUILD_TESTS=OFF -DSWARM_BUILD_BENCHMARKS=OFF \
 && cmake --build /build -j "$(nproc)" \
 && cmake --install /build --prefix /opt/quadswarm \
 && { ccache --show-stats | grep -E "Hits|Misses|Cacheable" || true; }
LABEL org.opencontainers.image.title="quadswarm"

# Test stage: `docker build --target test -f docker/Dockerfile .` (scripts/containers.sh
# fresh-test). The test set-up on the clean system, then the unit tests built and run there.
# The build stage's build directory is reused, so only the tests compile (the flags stay the
# same: -Werror is the native build's check, scripts/test.sh).
FROM build AS test
RUN --mount=type=secret,id=ca --mount=type=cache,target=/root/.npm \
    if [ -s /run/secrets/ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca; fi \
 && bash scripts/setup.sh test \
 && rm -rf /var/lib/apt/lists/*
COPY . .
RUN --mount=type=cache,target=/ccache --mount=type=cache,target=/root/.npm --mount=type=secret,id=ca \
    if [ -s /run/secrets/ca ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca; fi \
 && cmake -S . -B /build -DSWARM_BUILD_TESTS=ON \
 && cmake --build /build -j "$(nproc)" \
 && cd /build && ctest --output-on-failure -j "$(nproc)" -L unit

# Runtime stage: shared libraries of the installed binaries only, and a non-root user. /data is
# the server's data dir: mount a volume there (the compose files do); the image declares none, so
# agent containers get no anonymous volumes.
FROM debian:bookworm-slim AS runtime
ARG RUNTIME_PACKAGES="libfastrtps2.9 libfastcdr1 libfoonathan-memory0.7.2 libtinyxml2-9 libprotobuf32 libsqlite3-0 libspdlog1.10 libfmt9 libssl3 libcpp-httplib0.11 libbrotli1 fastdds-tools curl ca-certificates"
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends ${RUNTIME_PACKAGES} \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --create-home --home-dir /home/swarm swarm \
 && mkdir -p /data && chown swarm:swarm /data
COPY --from=build /opt/quadswarm /opt/quadswarm
ENV PATH=/opt/quadswarm/bin:$PATH
USER swarm
WORKDIR /home/swarm
EXPOSE 8080 11811/udp
CMD ["swarm_server", "--help"]
LABEL org.opencontainers.image.title="quadswarm"
