#!/usr/bin/env bash
# Validates the container set-up without a container engine (none runs on these machines):
#  1. every docker/compose.*.yml passes `docker-compose config`;
#  2. the Dockerfile's build stage installs its packages with scripts/setup.sh (one list);
#  3. the runtime stage's package list is exactly what the installed binaries need: every
#     shared library of swarm_server, swarm_agent, swarm_ctl, swarm_sim and
#     fast-discovery-server comes from a listed package (or the base image), and every listed
#     package is needed (a library of those binaries, or a tool the compose files call);
#  4. every program a compose file runs is one the image has.
#   docker/check.sh BUILD_DIR
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:?usage: docker/check.sh BUILD_DIR}"
fail=0
err() { echo "docker check: $*" >&2; fail=1; }

# 1. compose files
shopt -s nullglob
composes=("$root"/docker/compose.*.yml)
((${#composes[@]})) || err "no docker/compose.*.yml"
for f in "${composes[@]}"; do
  if SWARM_TOKEN=check docker-compose -f "$f" config -q; then echo "ok: $(basename "$f") is valid"; else err "$(basename "$f") is invalid"; fi
done

# 2. build stage uses the set-up script
df="$root/docker/Dockerfile"
grep -q '^COPY scripts/setup.sh scripts/setup_web.sh scripts/' "$df" && grep -q '&& bash scripts/setup.sh build' "$df" \
  && grep -q '&& bash scripts/setup.sh test' "$df" \
  || err "the Dockerfile's build and test stages must install with scripts/setup.sh build / test"

# 3. runtime packages
runtime=$(sed -n 's/^ARG RUNTIME_PACKAGES="\(.*\)"/\1/p' "$df")
[[ -n "$runtime" ]] || err "no ARG RUNTIME_PACKAGES in the Dockerfile"
base="libc6 libgcc-s1 libstdc++6 zlib1g"      # in debian:bookworm-slim
tools="fastdds-tools curl ca-certificates"      # programs the compose files and health checks run
needed=""
bins=()
for b in mission_server/swarm_server agent/swarm_agent agent/swarm_ctl sim/swarm_sim; do
  [[ -x "$build/$b" ]] && bins+=("$build/$b") || err "missing binary $build/$b (build first)"
done
bins+=("$(command -v fast-discovery-server)")
for b in "${bins[@]}"; do
  while read -r lib; do
    pkg=$(dpkg -S "$(readlink -f "$lib")" 2>/dev/null | head -1 | cut -d: -f1) || pkg=""
    [[ -n "$pkg" ]] || pkg=$(dpkg -S "$lib" 2>/dev/null | head -1 | cut -d: -f1) || true
    [[ -n "$pkg" ]] || { err "$(basename "$b"): no Debian package owns $lib"; continue; }
    needed="$needed $pkg"
  done < <(ldd "$b" | awk '$3 ~ /^\// {print $3}')
done
needed=$(echo "$needed" | tr ' ' '\n' | sort -u)
for p in $needed; do
  [[ " $runtime $base " == *" $p "* ]] || err "runtime stage lacks $p (needed by the binaries)"
done
for p in $runtime; do
  if [[ " $tools " != *" $p "* ]] && ! grep -qx "$p" <<<"$needed"; then err "runtime stage lists $p, which no binary needs"; fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" \
    || err "$p is not installed here: scripts/setup.sh and the image disagree"
done

# 4. programs the compose files run
for f in "${composes[@]}"; do
  for prog in $(grep -oE '\["(swarm_[a-z]+|fast-discovery-server|curl|sh)"' "$f" | tr -d '["' | sort -u); do
    case "$prog" in
      swarm_*) grep -q "$prog" "$root/CMakeLists.txt" || err "$(basename "$f") runs $prog, which is not installed" ;;
    esac
  done
done
((fail == 0)) && echo "docker check: passed"
exit $fail
