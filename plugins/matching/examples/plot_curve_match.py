"""Figure of the curve-matching example (Cotter 2008's kind of result).

    cargo run --release -p vpm-matching --example curve_match -- OUT          # about 1-3 min
    python3 plugins/matching/examples/plot_curve_match.py OUT [FIGURE_STEM]

Reads OUT/{template,target,matched,grid_lines,matching}.csv and writes FIGURE_STEM.png and
FIGURE_STEM.svg (default OUT/curve_match): (a) the template circle, the target shape, the
template shot to t = T and the grid lines carried by the same flow; (b) the objective, its
data term and the gradient norm against the L-BFGS iteration. Needs numpy and matplotlib.
"""
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def table(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def closed(t):
    return np.append(t["x"], t["x"][0]), np.append(t["y"], t["y"][0])


def main():
    out = Path(sys.argv[1])
    stem = Path(sys.argv[2]) if len(sys.argv) > 2 else out / "curve_match"
    tpl, tgt, mat = (table(out / f"{n}.csv") for n in ("template", "target", "matched"))
    grid, hist = table(out / "grid_lines.csv"), table(out / "matching.csv")
    plt.rcParams.update({"font.size": 10, "axes.labelsize": 11, "legend.fontsize": 9})
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 4.8), gridspec_kw={"width_ratios": [1, 1.15]})
    for i in np.unique(grid["line"]):
        sel = grid["line"] == i
        ax.plot(grid["x"][sel], grid["y"][sel], color="0.72", lw=0.7, zorder=1,
                label="grid lines carried by the flow" if i == 0 else None)
    ax.plot(*closed(tpl), color="tab:blue", lw=1.6, label=f"template ({len(tpl['x'])} points)")
    ax.plot(*closed(tgt), color="tab:red", lw=2.4, alpha=0.55, label=f"target ({len(tgt['x'])} points)")
    ax.plot(*closed(mat), color="k", lw=1.1, ls="--", label="template shot to t = T")
    ax.set_aspect("equal")
    ax.set_xlim(0.05, 0.95)
    ax.set_ylim(0.05, 0.95)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("(a) circle matched to a three-lobed shape")
    ax.legend(loc="lower left", framealpha=0.9)
    it = hist["iteration"]
    bx.semilogy(it, hist["objective"], color="k", lw=1.4, label="objective J")
    bx.semilogy(it, hist["data"], color="tab:red", lw=1.2, label="data term |C(T) − C_target|²/(2σ²)")
    bx.semilogy(it, hist["energy"], color="tab:blue", lw=1.2, label="kinetic energy E(P₀)")
    bx.semilogy(it, hist["grad_norm"], color="0.45", lw=1.0, ls=":", label="‖∇J‖")
    bx.set_xlabel("L-BFGS iteration")
    bx.set_ylabel("value")
    bx.set_title("(b) convergence")
    bx.grid(True, which="major", color="0.88", lw=0.6)
    bx.legend(loc="upper right", framealpha=0.9)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{stem}.{ext}", dpi=160)
    print(f"wrote {stem}.png and {stem}.svg")


if __name__ == "__main__":
    main()
