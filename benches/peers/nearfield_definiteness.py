"""Definiteness of the particle kernel on the Fig 5 lattice (2 particles per cell, spacing h/2):
the matrix [K_tot(Q_a, Q_b)] is block circulant (2×2 blocks per cell); its eigenvalues are those
of the 2×2 symbol matrices. Prints min eigenvalue / max eigenvalue, and the wavenumber k·α."""
import os
import sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from nearfield_proto import Model, configs

for n in (4, 8, 16, 32):
    for cfg in ('alpha', 'cells'):
        rc, r1 = configs(n, cfg)
        out = []
        for form, variant in (('old', 'sn'), ('new', 'sn'), ('new', 'pre')):
            m = Model(n, form, variant, rc, r1)
            N = m.N
            q = (np.arange(2 * N) + 0.5) * (m.h / 2)
            B = np.empty((2, 2, N))
            for s in range(2):
                for t in range(2):
                    B[s, t] = m.kernel(np.full(N, q[s]), q[2 * np.arange(N) + t])
            F = np.fft.fft(B, axis=2)                       # Σ_j B(j) e^{-iθj}
            a, d, c = F[0, 0].real, F[1, 1].real, F[0, 1]
            tr, det = a + d, a * d - np.abs(c) ** 2
            disc = np.sqrt(np.maximum(tr**2 / 4 - det, 0))
            lo, hi = tr / 2 - disc, tr / 2 + disc
            k = np.argmin(lo)
            th = 2 * np.pi * min(k, N - k) / N
            out.append('%s-%s %+.2e (kα=%.1f)' % (form, variant, lo.min() / hi.max(), th / m.h))
        print('n=%2d %-5s' % (n, cfg), ' | '.join(out), flush=True)
