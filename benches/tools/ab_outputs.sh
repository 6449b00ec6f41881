#!/usr/bin/env bash
# Two builds of the `vpm` program, output for output: runs the same eight short scenes with
# each (Fig 8 with fixed point + tracers, with Newton, with Stormer-Verlet + tracers; the 1D
# demo; the dam break; Fig 10 with J; the 2D hump; EPDiff with potential energy) and compares
# every NPY file byte by byte.
# Usage: benches/tools/ab_outputs.sh VPM_A VPM_B [WORKDIR]   (exit 1 if any file differs)
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 VPM_A VPM_B [WORKDIR]" >&2; exit 2; }
a=$(realpath "$1"); b=$(realpath "$2")
work=${3:-$(mktemp -d)}
scenes="$(cd "$(dirname "$0")/../../scenes" && pwd)"
common=(--set 'output.plots=[]' --quiet)
fields=(--set 'output.fields=["q","p","u"]')
runs() {
  local bin=$1 out=$2
  mkdir -p "$out"
  "$bin" run "$scenes/fig08-tophat-2d.toml" --out "$out/fp" --set time.t_end=0.1 --set output.tracers=true "${fields[@]}" "${common[@]}"
  "$bin" run "$scenes/fig08-tophat-2d.toml" --out "$out/nw" --set time.t_end=0.05 --set solver.kind=newton "${fields[@]}" "${common[@]}"
  "$bin" run "$scenes/fig08-tophat-2d.toml" --out "$out/sv" --set time.t_end=0.05 --set time.scheme=stormer-verlet --set output.tracers=true "${fields[@]}" "${common[@]}"
  "$bin" run "$scenes/demo.toml" --out "$out/demo" --set time.t_end=4 "${common[@]}"
  "$bin" run "$scenes/swe-dam-break.toml" --out "$out/dam" --set time.t_end=0.1 "${common[@]}"
  "$bin" run "$scenes/fig10-pj.toml" --out "$out/fig10" --set time.t_end=0.2 "${common[@]}"
  "$bin" run "$scenes/swe-hump-2d.toml" --out "$out/hump" --set time.t_end=0.05 "${common[@]}"
  "$bin" run "$scenes/epdiff-potential-2d.toml" --out "$out/pot" --set time.t_end=0.02 "${fields[@]}" "${common[@]}"
}
[ ! -e "$work/A" ] && [ ! -e "$work/B" ] || { echo "$work/A or $work/B exists; give an empty WORKDIR" >&2; exit 2; }
runs "$a" "$work/A"
runs "$b" "$work/B"
n=0 d=0
while IFS= read -r f; do
  n=$((n + 1))
  if ! cmp -s "$work/A/$f" "$work/B/$f"; then
    d=$((d + 1))
    echo "differs: $f"
  fi
done < <(cd "$work/A" && find . -name '*.npy' | sort)
echo "$n NPY files compared, $d differ (outputs in $work)"
[ "$d" = 0 ]
