# One image for the mission server, the agents and the Fast DDS discovery server.
#   docker build -f docker/Dockerfile -t quadswarm .        (from the repository root)
# Build stage: the project's own set-up script installs every build dependency, so the image
# and a developer machine use the same Debian packages (checked by docker/check_packages.sh).
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY scripts/setup.sh scripts/setup.sh
RUN bash scripts/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DSWARM_BUILD_TESTS=OFF -DSWARM_BUILD_BENCHMARKS=OFF \
 && cmake --build /build -j "$(nproc)" \
 && cmake --install /build --prefix /opt/quadswarm

# Runtime stage: shared libraries of the installed binaries only, and a non-root user.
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
VOLUME ["/data"]
EXPOSE 8080 11811/udp
CMD ["swarm_server", "--help"]
