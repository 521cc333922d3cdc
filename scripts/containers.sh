#!/usr/bin/env bash
# Prepares a container engine and builds the project's image (docs/deployment.md).
#
#   scripts/containers.sh [engine]     prepare an engine, print what it uses
#   scripts/containers.sh env          the same, then print shell lines to eval:
#                                      SWARM_ENGINE, SWARM_COMPOSE, CONTAINERS_CONF
#   scripts/containers.sh build        engine, then build quadswarm:latest (the runtime stage)
#   scripts/containers.sh fresh-test   engine, then build the Dockerfile's test stage: the
#                                      project's set-up and unit tests on a clean Debian 12
#   scripts/containers.sh sizes        the sizes of the build, test and runtime images
#   scripts/containers.sh possible     exit 0 if an engine can be used or set up here, else 77
#
# The engine: Docker when a Docker engine answers (`docker info`); otherwise Debian's podman,
# set up only as far as this machine needs:
#   * podman, podman-compose, runc, the CNI dnsname plugin (the compose services find each
#     other by name) and debootstrap are installed with apt-get when missing (said first);
#   * podman's defaults are tried on a throw-away container first; only when they fail is the
#     project's docker/podman/containers.conf used, through CONTAINERS_CONF (nothing in /etc
#     is changed);
#   * the base image debian:bookworm (also tagged bookworm-slim) is pulled, and made with
#     debootstrap from Debian's archive only when no registry can be reached.
# The host's CA bundle, when present, is passed to image builds as the build secret `ca` (npm
# inside the build trusts a TLS-inspecting proxy with it); it is never stored in an image.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
image="${SWARM_IMAGE:-quadswarm:latest}"
base_ref="docker.io/library/debian"
say() { echo "containers: $*" >&2; }
die() { echo "containers: $*" >&2; exit 1; }

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

engine=""
compose=()

docker_answers() { command -v docker >/dev/null 2>&1 && timeout 20 docker info >/dev/null 2>&1; }

install_missing() {
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  say "installing ${missing[*]} (apt-get)"
  export DEBIAN_FRONTEND=noninteractive
  if ! $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null; then
    $SUDO apt-get update -q >/dev/null
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

# A local debian:bookworm: pulled when a registry answers, else made with debootstrap.
base_image() {
  if podman image exists "$base_ref:bookworm" && podman image exists "$base_ref:bookworm-slim"; then
    return 0
  fi
  if ! podman image exists "$base_ref:bookworm"; then
    if timeout 60 podman pull -q "$base_ref:bookworm" >/dev/null 2>&1; then
      say "pulled $base_ref:bookworm"
    else
      local dir
      dir="$(mktemp -d /var/tmp/quadswarm-rootfs.XXXXXX)"
      say "no registry answers: making $base_ref:bookworm with debootstrap (minbase, a few minutes)"
      if ! $SUDO debootstrap --variant=minbase bookworm "$dir" http://deb.debian.org/debian >"$dir.log" 2>&1; then
        tail -20 "$dir.log" >&2
        $SUDO rm -rf "$dir" "$dir.log"
        die "debootstrap failed"
      fi
      $SUDO tar -C "$dir" -c . | podman import -q - "$base_ref:bookworm" >/dev/null
      $SUDO rm -rf "$dir" "$dir.log"
      say "made $base_ref:bookworm"
    fi
  fi
  if ! podman image exists "$base_ref:bookworm-slim"; then
    timeout 60 podman pull -q "$base_ref:bookworm-slim" >/dev/null 2>&1 \
      || podman tag "$base_ref:bookworm" "$base_ref:bookworm-slim"
  fi
}

# podman's defaults where they work, the project's containers.conf where they do not.
podman_settings() {
  local out
  if out=$(podman run --rm --network none "$base_ref:bookworm" true 2>&1); then
    return 0
  fi
  export CONTAINERS_CONF="$root/docker/podman/containers.conf"
  if podman run --rm --network none "$base_ref:bookworm" true >/dev/null 2>&1; then
    say "podman's defaults fail here (${out##*: }); using CONTAINERS_CONF=$CONTAINERS_CONF"
    return 0
  fi
  die "podman cannot start a container, with its defaults ($out) nor with $CONTAINERS_CONF"
}

prepare_engine() {
  if docker_answers; then
    engine=docker
    if docker compose version >/dev/null 2>&1; then compose=(docker compose)
    elif command -v docker-compose >/dev/null 2>&1; then compose=(docker-compose)
    else die "a Docker engine answers but neither 'docker compose' nor docker-compose is installed"
    fi
    return 0
  fi
  install_missing podman podman-compose runc golang-github-containernetworking-plugin-dnsname debootstrap
  engine=podman
  compose=(podman-compose)
  if [[ -z "${CONTAINERS_CONF:-}" ]]; then
    # The base image is needed to try the defaults; making it needs no container.
    base_image
    podman_settings
  else
    base_image
  fi
}

build_args() {
  local args=(-f "$root/docker/Dockerfile" --force-rm)
  [[ -s /etc/ssl/certs/ca-certificates.crt ]] && args+=(--secret "id=ca,src=/etc/ssl/certs/ca-certificates.crt")
  printf '%s\n' "${args[@]}"
}

build_target() {                # build_target STAGE TAG
  local stage="$1" tag="$2" t0 args
  mapfile -t args < <(build_args)
  t0=$(date +%s)
  say "building $tag (stage $stage) with $engine"
  if [[ "$engine" == docker ]]; then
    DOCKER_BUILDKIT=1 docker build "${args[@]}" --target "$stage" -t "$tag" "$root"
  else
    podman build "${args[@]}" --target "$stage" -t "$tag" "$root"
  fi
  say "built $tag in $(( $(date +%s) - t0 )) s"
  # The images this replaced (untagged now), and only the project's own.
  "$engine" image prune -f --filter label=org.opencontainers.image.title=quadswarm >/dev/null 2>&1 || true
}

sizes() {
  local t
  for t in quadswarm-build:latest quadswarm-test:latest "$image"; do
    if "$engine" image inspect "$t" >/dev/null 2>&1; then
      printf '%-26s %s MB\n' "$t" "$(( $("$engine" image inspect --format '{{.Size}}' "$t") / 1000000 ))"
    fi
  done
}

cmd="${1:-engine}"
case "$cmd" in
  possible)
    # Exit 0 when an engine answers or podman can be set up here, 77 (a test's "skipped") not.
    if docker_answers || command -v podman >/dev/null 2>&1 || [[ $(id -u) -eq 0 ]] || sudo -n true 2>/dev/null; then
      exit 0
    fi
    say "no Docker engine answers, and podman is not installed and cannot be without root"
    exit 77 ;;
  engine)
    prepare_engine
    say "engine $engine, compose '${compose[*]}'${CONTAINERS_CONF:+, CONTAINERS_CONF=$CONTAINERS_CONF}" ;;
  env)
    prepare_engine
    printf 'SWARM_ENGINE=%q\nSWARM_COMPOSE=%q\n' "$engine" "${compose[*]}"
    [[ -n "${CONTAINERS_CONF:-}" ]] && printf 'export CONTAINERS_CONF=%q\n' "$CONTAINERS_CONF"
    true ;;
  build)
    prepare_engine
    build_target build quadswarm-build:latest
    build_target runtime "$image" ;;
  fresh-test)
    prepare_engine
    build_target test quadswarm-test:latest ;;
  sizes)
    prepare_engine
    sizes ;;
  -h|--help|help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//' ;;
  *) die "unknown command '$cmd' (engine, env, build, fresh-test, sizes, possible; --help)" ;;
esac
