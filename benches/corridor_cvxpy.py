#!/usr/bin/env python3
"""The baseline of benches/corridor.sh: every cell of a scenario document (2-D cells given by
vertices, the single integrator, default parameters unless the document sets max_gain,
barrier_rate or disturbance_bound) as the same program splinetrack solves, written in CVXPY and
solved by Clarabel:

    maximize γ over G ∈ ℝ^{2×2}
      sym(G) + γI ⪯ 0,  σ_max(G) ≤ k̄,
      every wall i, running:  max_x fᵢᵀ(G + αI)x + max_p (−fᵢᵀG p) + max_v fᵢᵀv + w̄‖fᵢ‖₁ ≤ α gᵢ
      every wall i, at rest:  max_x fᵢᵀ(G + αI)x − fᵢᵀG P_n + w̄‖fᵢ‖₁ ≤ α gᵢ

(x over the cell's vertices, p over the control points, v over the velocity control points), in
each cell's vertex-centroid frame as splinetrack solves it. Prints one JSON line: the cells, how
many were solved (and of those, how many Clarabel called inaccurate), the rates, and the seconds spent importing, building and solving.

    python3 benches/corridor_cvxpy.py benches/corridor-100.json
"""

import json
import sys
import time
import warnings

T_START = time.perf_counter()
try:
    import cvxpy as cp
    import numpy as np
except ImportError as e:  # the caller skips the baseline
    print(f"cvxpy is not installed ({e})", file=sys.stderr)
    sys.exit(3)
T_IMPORTED = time.perf_counter()


def walls(vertices):
    """Unit outward normals and offsets of a convex polygon's edges (either orientation)."""
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    area2 = sum(v[k, 0] * v[(k + 1) % n, 1] - v[(k + 1) % n, 0] * v[k, 1] for k in range(n))
    sign = 1.0 if area2 > 0 else -1.0
    normals, offsets = [], []
    for k in range(n):
        d = v[(k + 1) % n] - v[k]
        f = sign * np.array([d[1], -d[0]]) / np.hypot(d[0], d[1])
        normals.append(f)
        offsets.append(f @ v[k])
    return normals, offsets


def cell_program(cell, segment, params):
    kbar = params.get("max_gain", 10.0)
    alpha = params.get("barrier_rate", 20.0)
    wbar = params.get("disturbance_bound", 0.0)
    verts = np.asarray(cell["vertices"], dtype=float)
    centre = verts.mean(axis=0)
    verts = verts - centre
    normals, offsets = walls(verts)
    cps = np.asarray(segment["control_points"], dtype=float) - centre
    n = len(cps) - 1
    vel = n / segment["duration"] * (cps[1:] - cps[:-1])
    G = cp.Variable((2, 2))
    gamma = cp.Variable()
    cons = [
        -(G + G.T) / 2 - gamma * np.eye(2) >> 0,
        cp.sigma_max(G) <= kbar,
    ]
    for f, g in zip(normals, offsets):
        x_term = cp.max(cp.hstack([f @ G @ x + alpha * (f @ x) for x in verts]))
        p_term = cp.max(cp.hstack([-(f @ G @ p) for p in cps]))
        v_max = max(f @ v for v in vel)
        robust = wbar * np.abs(f).sum()
        cons.append(x_term + p_term + v_max + robust <= alpha * g)
        cons.append(x_term - f @ G @ cps[-1] + robust <= alpha * g)
    return cp.Problem(cp.Maximize(gamma), cons), gamma


def main():
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    with open(sys.argv[1]) as fh:
        doc = json.load(fh)
    params = doc.get("parameters", {})
    build = solve = 0.0
    rates, solved, inaccurate = [], 0, 0
    for cell, segment in zip(doc["cells"], doc["segments"]):
        t0 = time.perf_counter()
        prob, gamma = cell_program(cell, segment, params)
        t1 = time.perf_counter()
        prob.solve(solver=cp.CLARABEL)
        t2 = time.perf_counter()
        build += t1 - t0
        solve += t2 - t1
        if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            solved += 1
            inaccurate += prob.status == cp.OPTIMAL_INACCURATE
            rates.append(float(gamma.value))
    print(json.dumps({
        "cells": len(doc["cells"]),
        "solved": solved,
        "inaccurate": inaccurate,
        "min_rate": min(rates) if rates else None,
        "max_rate": max(rates) if rates else None,
        "import_s": T_IMPORTED - T_START,
        "build_s": build,
        "solve_s": solve,
        "total_s": time.perf_counter() - T_START,
    }))


if __name__ == "__main__":
    main()
