#!/usr/bin/env bash
# Issue #25's 2-ranks-against-1 measurement (BENCHMARKS §9): paired runs of the distributed
# Euler-A step on the 3D case (`distributed/examples/mpi_euler_a_timing.rs`, 32³), one thread
# per rank, the order alternating. The host is shared, so each pair starts only after a
# second in which the CPUs were ≥ 90 % idle (from /proc/stat); the busy share before and
# after each pair is printed with it. Usage: benches/tools/mpi_pairs.sh [pairs] [seconds]
# (defaults 10 and 900). Needs the example built:
#   cargo build --release -p vpm-distributed --features mpi --example mpi_euler_a_timing
set -u
cd "$(dirname "$0")/../.."
export RAYON_NUM_THREADS=1
pairs=${1:-10}
deadline=$(($(date +%s) + ${2:-900}))
busy() {
    read -r _ a b c d e f g h _ </proc/stat
    local t1=$((a + b + c + d + e + f + g + h)) i1=$((d + e))
    sleep 1
    read -r _ a b c d e f g h _ </proc/stat
    local t2=$((a + b + c + d + e + f + g + h)) i2=$((d + e))
    echo $((100 - 100 * (i2 - i1) / (t2 - t1)))
}
run() {
    mpirun --allow-run-as-root --oversubscribe --bind-to none -np "$1" \
        target/release/examples/mpi_euler_a_timing 32 9 2>&1 | tail -1 |
        sed 's/.*median \([0-9.]*\) ms.step (min \([0-9.]*\), max \([0-9.]*\)).*/\1 \2 \3/'
}
k=0
while [ "$k" -lt "$pairs" ] && [ "$(date +%s)" -lt "$deadline" ]; do
    b=$(busy)
    [ "$b" -gt 10 ] && continue
    if [ $((k % 2)) -eq 0 ]; then o1=$(run 1); o2=$(run 2); else o2=$(run 2); o1=$(run 1); fi
    echo "pair $k busy-before ${b}% busy-after $(busy)% | 1 rank (median min max ms): $o1 | 2 ranks: $o2 | $(date -u +%H:%M:%S)"
    k=$((k + 1))
done
