"""Paper Fig 8 from Python: |u| at t = 0, 0.45, 1.5, 3.4 from a top-hat momentum.

The setup of scenes/fig08-tophat-2d.toml built with NumPy: a 3.2^2 periodic box, 128^2
grid, 256^2 lattice (only the 16 x 32 particles under the hat carry momentum, so only they
are integrated, as `vpm run` does), cubic B-splines, EPDiff-H^1 with alpha = 0.2,
symplectic Euler A, dt = 1e-3.

    python python/examples/fig08.py                 # the full run (3400 steps), fig08.png
    python python/examples/fig08.py --t-end 0.5     # a shorter one

matplotlib is optional (pip install matplotlib); without it the snapshots are saved to
fig08.npz instead of drawn.
"""

import argparse

import numpy as np

import vpm

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--t-end", type=float, default=3.4)
ap.add_argument("--out", default="fig08.png")
args = ap.parse_args()

L, cells, per_axis, alpha, dt = 3.2, 128, 256, 0.2, 1e-3
x = (np.arange(per_axis) + 0.5) * L / per_axis                 # lattice, offset 1/2
q = np.stack(np.meshgrid(x, x, indexing="ij"), axis=-1).reshape(-1, 2)
hat = (q[:, 0] > 1.1) & (q[:, 0] < 1.3) & (q[:, 1] > 1.4) & (q[:, 1] < 1.8)
q = q[hat]
p = np.zeros_like(q)
p[:, 0] = 1.0 * (L / per_axis) ** 2                            # P = m(Q) x volume

grid = vpm.Grid([cells, cells], [L, L])
integ = vpm.Integrator(grid, vpm.Model("epdiff-h1", alpha=alpha), q, p,
                       basis="bspline3", scheme="symplectic-euler-a", solver="fixed-point", tol=1e-12)
times = [t for t in (0.0, 0.45, 1.5, 3.4) if t <= args.t_end + 1e-12]
steps = int(round(args.t_end / dt))
plot_steps = {int(round(t / dt)) for t in times} | {steps}
snaps = {}


def keep(it):
    if it.step_count in plot_steps:
        snaps[it.t] = np.linalg.norm(it.u, axis=-1)


traj = integ.run(dt, steps, every=50 if steps % 50 == 0 else 1, callback=keep, record=(), progress=True)
print(f"{len(q)} particles, {steps} steps; energy drift {abs(traj.energy[-1] / traj.energy[0] - 1):.2e}")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    np.savez("fig08.npz", **{f"speed_t{t:g}": s for t, s in snaps.items()})
    print("matplotlib is not installed: |u| snapshots saved to fig08.npz")
else:
    fig, axes = plt.subplots(1, len(snaps), figsize=(4 * len(snaps), 4), squeeze=False)
    for ax, (t, s) in zip(axes[0], sorted(snaps.items())):
        ax.imshow(s.T, origin="lower", extent=[0, L, 0, L], cmap="viridis")
        ax.set_title(f"|u|, t = {t:g}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")
