"""Node-switch residual (K_h^S − S K_h)/K_h vs the predicted (h²/3)(S'' − 2S'/α), and the
scaling of the pre-corrected residual with h (α-switch rc = α, r1 = α/2)."""
import os
import sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from nearfield_proto import Model, switch, exact_g, L_BOX

rng = np.random.default_rng(2)
for n in (8, 16, 32, 64, 128):
    row = [n]
    for variant in ('sn', 'pre'):
        m = Model(n, 'new', variant, 1.0, 0.5)
        M = 20000
        x = rng.uniform(0, L_BOX, M)
        d = rng.uniform(0.3, 1.2, M)
        y = np.mod(x - d, L_BOX)
        lx, ly = m.locate(x), m.locate(y)
        khs, _ = m.mesh_pair(lx, ly, m.cs)
        kh, _ = m.mesh_pair(lx, ly, m.g)
        s, ds, d2s = switch(d, 0.5, 1.0)
        e = (khs - s * kh) / kh
        pred = (m.h**2 / 3) * (d2s - 2 * ds) if variant == 'sn' else 0 * d
        res = e - pred
        k = np.argmax(np.abs(res))
        # residual away from the joints (more than 3h from r1 and rc)
        away = (np.abs(d - 0.5) > 3 * m.h) & (np.abs(d - 1.0) > 3 * m.h)
        row += [np.abs(e).max(), np.abs(res).max(), d[k], np.abs(res[away]).max() if away.any() else np.nan]
    print('n=%3d | sn: max|E/Kh| %.2e  max|E/Kh − pred| %.2e (at d=%.3f, away from joints %.2e) | pre: max %.2e  (%.2e, d=%.3f, away %.2e)'
          % tuple(row[:4] + [row[4]] + row[6:8] + [row[8]]) if False else
          'n=%3d | sn: max|E/Kh| %.2e, max|E/Kh-pred| %.2e at d=%.3f, away-from-joints %.2e | pre: max|E/Kh| %.2e at d=%.3f, away-from-joints %.2e'
          % (row[0], row[1], row[2], row[3], row[4], row[5], row[7], row[8]))
