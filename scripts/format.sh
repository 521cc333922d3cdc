#!/usr/bin/env bash
# The project's C++ style (.clang-format), applied or checked with Debian 12's clang-format 14.
#
#   scripts/format.sh           rewrites every C++ source in place
#   scripts/format.sh --check   changes nothing; lists each file that differs and exits 1
#                               (scripts/test.sh runs this before it builds)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
mode="${1:-apply}"
case "$mode" in
  apply|--check) ;;
  *) echo "format: unknown argument '$mode' (expected nothing or --check)" >&2; exit 2 ;;
esac
command -v clang-format >/dev/null 2>&1 || {
  echo "format: clang-format not found (scripts/setup.sh installs it)" >&2; exit 2; }

# The tracked C++ sources; outside a git checkout (an image's copy of the tree), the same
# folders by name. Generated code lives in the build directory and is never listed.
dirs=(core util dds agent sim mission_server idl tests bench fuzz)
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files -- "${dirs[@]/%//*.cpp}" "${dirs[@]/%//*.hpp}" "${dirs[@]/%//*.h}")
else
  mapfile -t files < <(find "${dirs[@]}" -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' \) | sort)
fi
((${#files[@]})) || { echo "format: no C++ sources found under ${dirs[*]}" >&2; exit 2; }

if [[ "$mode" == apply ]]; then
  clang-format -i "${files[@]}"
  echo "format: ${#files[@]} files formatted"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if ((${#bad[@]})); then
  echo "format: ${#bad[@]} of ${#files[@]} files differ from .clang-format; run scripts/format.sh:" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "format: ${#files[@]} files match .clang-format"
