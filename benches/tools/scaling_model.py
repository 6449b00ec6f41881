#!/usr/bin/env python3
r"""Scaling model of a distributed VPM step (issue #25): bytes each rank exchanges per step for
the halos, the FFT transposes and the particle migration, against its compute, for n³ grids
on R ranks; the predicted parallel efficiency; and the largest run that fits one machine.

The case is the 3D benchmark's (`benches/sheet3d_step.rs`) scaled up: an n³ grid, 2 particles
per cell per axis (N = 8 n³), cubic B-splines, EPDiff-H¹ with symplectic Euler A and fixed
point, every particle moved, k = 2 fixed-point iterations per step (what the predictor gives),
so k + 1 = 3 H solves (3 components each) per step.

Decomposition (what `vpm-distributed` builds, and what it would need beyond that):
  slabs   along the last axis while R ≤ n / w (w = 2 planes: the cubic's halo is 1 plane below
          and 2 above a block, and each block must be as thick as the wider one); a halo
          exchange sends (lo + hi) = 3 planes of n² nodes; an FFT transpose is one all-to-all
          over all R ranks moving the whole block;
  pencils beyond that (R = R1 × R2, R1 = R2 = √R where possible): the halo is 3 planes on
          four faces of an (n/R1) × (n/R2) × n block; an FFT needs two all-to-alls each way,
          over groups of R1 and R2 ranks (not built: say so when the table uses them).

Per step and rank (d = 3 components, 8-byte floats):
  halos      2k exchanges (the spread's sum onto the owners, the fill before the gather)
             + 1 (the last velocity's fill for Q′ and the tracers): (2k + 1) · 3 · face · d · 8
  transposes (k + 1) solves · 2 directions · (1 or 2 all-to-alls) · d · 8 · n³/R · (1 − 1/g)
  migration  the particles within |u|Δt of a block face leave: 2 · CFL / (block planes)
             of the rank's particles, 56 bytes each (Q, P, the input index; 128 with J)
Time = bytes / β + messages · λ, with β the per-rank bandwidth of an all-to-all across nodes
(default 1 GB/s: a 200 Gb/s node link shared by 24 ranks) and λ = 2 µs per message.
Compute, from this machine's measurements (BENCHMARKS §7, 2 threads, ×2 to one core):
  particles  92 ns per particle per step per core (all passes, tracers included)
  solves     35 ns per node per 3-component solve per core at 64³, × log2(n)/6 (FFT)
Of the two layouts the one with the higher efficiency is shown. Efficiency E = compute / (compute + communication): no overlap of the two is assumed, so E
is a lower bound for a code that overlaps halos with the interior passes (this one does not).

Memory per rank: 145 bytes per particle and 250 per grid node (BENCHMARKS §7, the whole
process), plus the transposes' receive buffers (d · 8 · 2 bytes per node).

Usage: python3 benches/tools/scaling_model.py [--beta GB/s] [--latency us] [--cfl C]
"""
from __future__ import annotations

import argparse
import math

D = 3
K_ITER = 2
HALO_PLANES = 3  # lo 1 + hi 2 for the cubic
HALO_WIDTH = 2  # the thicker side: the least planes a block may have
PARTICLE_NS = 92.0
SOLVE_NS_64 = 35.0
BYTES_PER_PARTICLE = 145.0
BYTES_PER_NODE = 250.0 + D * 8 * 2


def layouts(n: int, ranks: int):
    """The decompositions of n³ on `ranks` that are thick enough: ('slabs', (R,)) and
    ('pencils', (R1, R2))."""
    out = []
    if ranks <= n // HALO_WIDTH:
        out.append(("slabs", (ranks,)))
    r1 = int(math.isqrt(ranks))
    while ranks % r1:
        r1 -= 1
    r2 = ranks // r1
    if r1 > 1 and max(r1, r2) <= n // HALO_WIDTH:
        out.append(("pencils", (r1, r2)))
    return out


def model(n: int, ranks: int, beta: float, lam: float, cfl: float):
    """The better (higher-efficiency) decomposition's figures, or None if none is thick enough."""
    best = None
    for lay in layouts(n, ranks):
        m = model_of(n, ranks, lay, beta, lam, cfl)
        if best is None or m["eff"] > best["eff"]:
            best = m
    return best


def model_of(n: int, ranks: int, lay, beta: float, lam: float, cfl: float):
    kind, groups = lay
    nodes = n**3 / ranks
    particles = 8 * n**3 / ranks
    if kind == "slabs":
        face = n * n
        thin = n / ranks
        halo_msgs = 2
    else:
        r1, r2 = groups
        face = n * (n / r1 + n / r2)
        thin = min(n / r1, n / r2)
        halo_msgs = 8  # four faces and their corners folded into two sends per axis direction
    exchanges = 2 * K_ITER + 1
    halo_bytes = exchanges * HALO_PLANES * face * D * 8
    solves = K_ITER + 1
    transpose_bytes = 0.0
    transpose_msgs = 0
    for g in groups:
        if g > 1:
            transpose_bytes += solves * 2 * D * 8 * nodes * (1 - 1 / g)
            transpose_msgs += solves * 2 * (g - 1)
    cells_per_rank_axis = 2 * thin  # particle planes in the thinnest block direction
    migrate_frac = min(1.0, 2 * cfl / cells_per_rank_axis)
    migrate_bytes = migrate_frac * particles * 56
    comm_bytes = halo_bytes + transpose_bytes + migrate_bytes
    messages = exchanges * halo_msgs + transpose_msgs + 2
    t_comm = comm_bytes / (beta * 1e9) + messages * lam * 1e-6
    t_comp = particles * PARTICLE_NS * 1e-9 + solves * nodes * SOLVE_NS_64 * 1e-9 * math.log2(n) / 6
    mem = particles * BYTES_PER_PARTICLE + nodes * BYTES_PER_NODE + halo_bytes / exchanges
    return {
        "kind": kind,
        "halo": halo_bytes,
        "transpose": transpose_bytes,
        "migrate": migrate_bytes,
        "t_comm": t_comm,
        "t_comp": t_comp,
        "eff": t_comp / (t_comp + t_comm),
        "mem": mem,
    }


def largest_fit(total_gib: float = 24.0, reserve_gib: float = 2.0) -> int:
    """The largest n (multiple of 16) whose whole run fits this machine on one process."""
    budget = (total_gib - reserve_gib) * 2**30
    n = 16
    while 8 * (n + 16) ** 3 * BYTES_PER_PARTICLE + (n + 16) ** 3 * BYTES_PER_NODE <= budget:
        n += 16
    return n


def mb(x: float) -> str:
    return f"{x / 1e6:.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--beta", type=float, default=1.0, help="per-rank all-to-all bandwidth, GB/s")
    ap.add_argument("--latency", type=float, default=2.0, help="per-message latency, µs")
    ap.add_argument("--cfl", type=float, default=0.05, help="|u|Δt/h of the fastest particles")
    a = ap.parse_args()
    print(f"β = {a.beta} GB/s per rank, λ = {a.latency} µs, CFL = {a.cfl}; MB per rank per step")
    print("| grid | ranks | layout | halos | transposes | migration | comm ms | compute ms | efficiency | GB per rank |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in (256, 512, 1024):
        for ranks in (8, 64, 512, 4096):
            m = model(n, ranks, a.beta, a.latency * 1.0, a.cfl)
            if m is None:
                print(f"| {n}³ | {ranks} | too thin | | | | | | | |")
                continue
            print(
                f"| {n}³ | {ranks} | {m['kind']} | {mb(m['halo'])} | {mb(m['transpose'])} | "
                f"{mb(m['migrate'])} | {m['t_comm'] * 1e3:.3g} | {m['t_comp'] * 1e3:.3g} | "
                f"{m['eff']:.2f} | {m['mem'] / 1e9:.3g} |"
            )
    n = largest_fit()
    print(
        f"largest n³ with 8n³ particles on this 24 GiB machine (one process): {n}³, "
        f"{8 * n**3 / 1e6:.0f}M particles, "
        f"{(8 * n**3 * BYTES_PER_PARTICLE + n**3 * BYTES_PER_NODE) / 2**30:.1f} GiB"
    )


if __name__ == "__main__":
    main()
