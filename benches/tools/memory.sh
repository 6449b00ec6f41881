#!/usr/bin/env bash
# The measurements behind the memory guard's figures (driver/src/limits.rs): peak resident
# bytes per integrated particle, for each scheme and each kind of model. (The address-space
# factor was found by bisecting `ulimit -v` with a vpm from before the guard knew the limit,
# 55a635f: this one refuses below its own estimate, so bisection would measure the guard.)
#
# Each run takes two steps and writes no plots; GNU time's maximum resident size at 5·10⁵ and
# 10⁶ particles gives the slope (bytes per particle), so the fixed cost drops out.
# Usage: benches/tools/memory.sh [path/to/vpm]    (default target/release/vpm)
#        ROWS="epdiff3 epdiff3-J masses3" benches/tools/memory.sh    (only those rows)
set -euo pipefail
cd "$(dirname "$0")/../.."
vpm="$(realpath "${1:-target/release/vpm}")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
two_steps() { sed 's/^t_end = .*/steps = 2/; s/^plots = .*/plots = []/; s/^plot_times.*//' "$1" > "$2"; }
two_steps scenes/fig08-tophat-2d.toml "$work/epdiff2.toml"
two_steps scenes/epdiff-potential-2d.toml "$work/masses2.toml"
two_steps scenes/epdiff-potential-1d.toml "$work/masses1.toml"
two_steps scenes/swe-dam-break.toml "$work/swe1.toml"
two_steps scenes/fig08-sheet-3d.toml "$work/epdiff3.toml"
two_steps scenes/epdiff-potential-3d.toml "$work/masses3.toml"
cat > "$work/epdiff1.toml" <<'TOML'
[model]
name = "epdiff-h1"
alpha = 0.5
[domain]
length = [40.0]
cells = [4096]
[[initial.momentum]]
profile = "sech2"
amplitude = [1.0]
width = 2.0
center = [10.0]
[time]
dt = 0.01
steps = 2
[output]
every = 1
tracers = true
plots = []
TOML
peak() { rm -rf "$work/o"; /usr/bin/time -f %M "$vpm" run "$@" -q --out "$work/o" 2>&1 >/dev/null | tail -1; }
slope() { # scene, extra sets..., then the two per_axis values
  local a b
  a=$(peak "${@:1:$#-2}" --set "particles.per_axis=${*: -2:1}")
  b=$(peak "${@:1:$#-2}" --set "particles.per_axis=${*: -1}")
  # Particles in each lattice: the product of its per_axis entries.
  local na nb
  na=$(tr -d '[]' <<<"${*: -2:1}" | tr ',' '*' | bc)
  nb=$(tr -d '[]' <<<"${*: -1}" | tr ',' '*' | bc)
  echo $(( (b - a) * 1024 / (nb - na) ))
}
echo "bytes per particle (threads: ${RAYON_NUM_THREADS:-one per core})"
printf '%-20s %8s %8s %8s %8s %8s %8s\n' scene se-a se-b sv midpoint comp-4 suzuki-4
for row in "epdiff1:--set output.tracers=true:[500000]:[1000000]" \
           "epdiff1-J:--set output.diagnostics=[\"energy\",\"pj\"]:[500000]:[1000000]" \
           "masses1::[500000]:[1000000]" "swe1::[500000]:[1000000]" \
           "epdiff2:--set output.tracers=true:[707,707]:[1000,1000]" \
           "epdiff2-J:--set output.tracers=true --set output.diagnostics=[\"energy\",\"pj\"]:[707,707]:[1000,1000]" \
           "masses2::[707,707]:[1000,1000]" \
           "epdiff3:--set output.tracers=true:[80,80,80]:[100,100,100]" \
           "epdiff3-J:--set output.tracers=true --set output.diagnostics=[\"energy\",\"pj\"]:[80,80,80]:[100,100,100]" \
           "masses3::[80,80,80]:[100,100,100]"; do
  IFS=: read -r name sets lo hi <<<"$row"
  # ROWS="epdiff3 masses3" measures only those rows.
  if [ -n "${ROWS:-}" ] && ! grep -qw -- "$name" <<<"$ROWS"; then continue; fi
  file="$work/${name%-J}.toml"
  line=$(printf '%-20s' "$name")
  for s in symplectic-euler-a symplectic-euler-b stormer-verlet implicit-midpoint composition-4 suzuki-4; do
    # shellcheck disable=SC2086
    line+=$(printf ' %8s' "$(slope "$file" $sets --set time.scheme=$s "$lo" "$hi")")
  done
  echo "$line"
done
