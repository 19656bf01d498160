"""LWPR's rule sets on seven tasks: this library's rules against the reference's.

Each task is learned with the same hyper-parameters and the same sample sequence under
``rules="reference"`` (the reference library's, lwpr 1.2.6) and ``rules="motorlearn"``
(this library's departures), optionally with the robust update; the table gives the test
nMSE (MSE / variance of the noiseless test targets, mean over outputs; median over seeds)
and the ratio to the reference rules. A departure is kept on by default only where it loses
no more than 5% nMSE on any task and wins on the median (benchmarks/README.md).

Tasks
-----
cross2       the LWPR paper's 2-D cross, 500 points, 20 epochs, the reference's MATLAB
             settings (init_D 25 I, init_alpha 250, w_gen 0.2, full D, meta)
cross25      the cross embedded in 25-D (23 irrelevant N(0, 0.05²) inputs, a random
             rotation; lwpr_cross.py task (c)), init_D 0.25 I, w_prune 0.7, 10 epochs
smooth8      8 inputs uniform on [-1, 1], 2 outputs (products and sines of the inputs),
             init_D 3 I, w_gen 0.1, 8,000 samples
invdyn2      inverse dynamics of the two-link arm (shadmehr1994 preset) carrying a 1 kg
             point load at the hand: τ = I(q) q̈ + C(q, q̇) q̇ + Jᵀ m (J q̈ + J̇ q̇),
             6 inputs (q, q̇, q̈), 2 outputs, 6,000 samples
invdyn7      inverse dynamics of a 7-joint arm (rigid_body_7dof below, recursive
             Newton-Euler with gravity), 21 inputs, torques of joints 1, 2 and 4,
             6,000 samples
hetero1      y = sin(2π x) + N(0, (0.02 + 0.3 x²)²) on [-1, 1], 2,000 samples
cross_out    cross2 with 1% gross outliers (5 of the 500 targets replaced by ±10)

Usage: python benchmarks/lwpr_rules_suite.py [--seeds 3] [--tasks a,b] [--json FILE]
       [--variants reference,motorlearn,robust,robust5]   (robustT: robust = T)
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from _common import code_version, write_json
from motorlearn.arm import TwoLinkArm
from motorlearn.lwpr import LWPR

MATLAB = dict(init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True)


def cross(x: np.ndarray) -> np.ndarray:
    x1, x2 = x[:, 0], x[:, 1]
    return np.maximum.reduce([np.exp(-10.0 * x1**2), np.exp(-50.0 * x2**2),
                              1.25 * np.exp(-5.0 * (x1**2 + x2**2))])  # fmt: skip


def grid41() -> np.ndarray:
    g = np.linspace(-1.0, 1.0, 41)
    return np.array([[a, b] for a in g for b in g])


def epochs(X: np.ndarray, Y: np.ndarray, n_epochs: int, rng: np.random.Generator) -> tuple:
    order = np.concatenate([rng.permutation(X.shape[0]) for _ in range(n_epochs)])
    return X[order], Y[order]


def task_cross2(rng: np.random.Generator, outliers: int = 0) -> dict[str, Any]:
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    if outliers:
        idx = rng.choice(500, outliers, replace=False)
        y[idx] = 10.0 * rng.choice([-1.0, 1.0], outliers)
    Xs, Ys = epochs(X, y[:, None], 20, rng)
    G = grid41()
    return dict(X=Xs, Y=Ys, Xt=G, Yt=cross(G)[:, None], hp=MATLAB)


def task_cross25(rng: np.random.Generator) -> dict[str, Any]:
    U = rng.uniform(-1, 1, (500, 2))
    y = cross(U) + 0.1 * rng.standard_normal(500)
    Q, R = np.linalg.qr(rng.standard_normal((25, 25)))
    Q = Q * np.sign(np.diag(R))
    X = np.hstack([U, 0.05 * rng.standard_normal((500, 23))]) @ Q.T
    G = grid41()
    Xt = np.hstack([G, 0.05 * rng.standard_normal((G.shape[0], 23))]) @ Q.T
    Xs, Ys = epochs(X, y[:, None], 10, rng)
    return dict(X=Xs, Y=Ys, Xt=Xt, Yt=cross(G)[:, None],
                hp=dict(MATLAB, init_D=0.25, w_prune=0.7))  # fmt: skip


def f8(X: np.ndarray) -> np.ndarray:
    y1 = np.sin(X[:, 0] * X[:, 1]) + X[:, 2] * X[:, 3] + np.sin(X[:, 4]) * X[:, 5]
    y2 = np.cos(X[:, 6] + X[:, 7]) * X[:, 0] + X[:, 1] * X[:, 4] * X[:, 7]
    return np.column_stack([y1, y2])


def task_smooth8(rng: np.random.Generator) -> dict[str, Any]:
    X = rng.uniform(-1, 1, (8000, 8))
    Xt = rng.uniform(-1, 1, (2000, 8))
    Y = f8(X) + 0.05 * rng.standard_normal((8000, 2))
    return dict(X=X, Y=Y, Xt=Xt, Yt=f8(Xt), hp=dict(init_D=3.0, w_gen=0.1))


def invdyn2(arm: TwoLinkArm, Z: np.ndarray, load: float = 1.0) -> np.ndarray:
    """Joint torques of the arm carrying a point mass ``load`` [kg] at the hand."""
    q, qd, qdd = Z[:, 0:2], Z[:, 2:4], Z[:, 4:6]
    tau = np.einsum("nij,nj->ni", arm.inertia(q), qdd) + np.einsum("nij,nj->ni",
                                                                    arm.coriolis(q, qd), qd)
    J = arm.jacobian(q)
    acc = np.einsum("nij,nj->ni", J, qdd) + np.einsum("nij,nj->ni", arm.jacobian_dot(q, qd), qd)
    return tau + load * np.einsum("nji,nj->ni", J, acc)


def task_invdyn2(rng: np.random.Generator) -> dict[str, Any]:
    arm = TwoLinkArm()
    lo = np.array([0.2, 0.3, -2.0, -2.0, -10.0, -10.0])
    hi = np.array([1.8, 2.5, 2.0, 2.0, 10.0, 10.0])
    Z = lo + (hi - lo) * rng.uniform(0, 1, (6000, 6))
    Zt = lo + (hi - lo) * rng.uniform(0, 1, (2000, 6))
    T = invdyn2(arm, Z)
    Tt = invdyn2(arm, Zt)
    T = T + 0.02 * np.std(T, axis=0) * rng.standard_normal(T.shape)
    scale = (hi - lo) / 2
    return dict(X=Z, Y=T, Xt=Zt, Yt=Tt,
                hp=dict(init_D=4.0, w_gen=0.1, norm_in=scale, norm_out=np.std(T, axis=0)))  # fmt: skip


# ----------------------------------------------------------------- a 7-joint rigid-body arm

# Denavit-Hartenberg parameters (a, α, d) of seven revolute joints [m, rad, m], a
# anthropomorphic layout (shoulder 3 axes, elbow, wrist 3 axes), and link masses [kg],
# centres of mass in link frames [m] and diagonal inertias about them [kg m²].
DH = np.array([[0.0, -np.pi / 2, 0.0], [0.0, np.pi / 2, 0.0], [0.05, -np.pi / 2, 0.30],
               [-0.05, np.pi / 2, 0.0], [0.0, -np.pi / 2, 0.25], [0.0, np.pi / 2, 0.0],
               [0.0, 0.0, 0.08]])  # fmt: skip
MASS = np.array([3.0, 2.5, 2.0, 1.5, 1.0, 0.6, 0.3])
COM = np.array([[0, 0, -0.05], [0, 0.05, 0], [0, 0, -0.12], [0, -0.03, 0], [0, 0, -0.10],
                [0, 0.02, 0], [0, 0, -0.03]], dtype=float)  # fmt: skip
INERTIA = np.array([[0.02, 0.02, 0.01], [0.015, 0.01, 0.015], [0.02, 0.02, 0.004],
                    [0.006, 0.004, 0.006], [0.008, 0.008, 0.002], [0.002, 0.002, 0.002],
                    [0.001, 0.001, 0.0005]])  # fmt: skip
GRAVITY = np.array([0.0, 0.0, -9.81])


def _dh(q: np.ndarray, a: float, alpha: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (N, 3, 3) and origin (3,)-in-parent offset of one DH transform."""
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(alpha), np.sin(alpha)
    R = np.zeros((*q.shape, 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = c, -s * ca, s * sa
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = s, c * ca, -c * sa
    R[:, 2, 1], R[:, 2, 2] = sa, ca
    p = np.stack([a * c, a * s, np.full_like(q, d)], axis=-1)
    return R, p


def rigid_body_7dof(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Joint torques (N, 7) by the recursive Newton-Euler algorithm (Luh, Walker & Paul
    1980; Craig, Introduction to Robotics, eq. 6.45-6.53), in world-frame vectors: the
    outward pass propagates ω, ω̇ and the origin acceleration (gravity as a base
    acceleration), the inward pass the link forces and moments; τ_i = z_iᵀ n_i."""
    N = q.shape[0]
    z = np.tile([0.0, 0.0, 1.0], (N, 1))
    Rw = np.tile(np.eye(3), (N, 1, 1))
    o = np.zeros((N, 3))
    w = np.zeros((N, 3))
    wd = np.zeros((N, 3))
    a_o = np.tile(-GRAVITY, (N, 1))
    zs, os_, cs, F, Nm = [], [], [], [], []
    for i in range(7):
        zi, oi = z, o  # joint i axis and position (frame i-1)
        w_new = w + qd[:, i : i + 1] * zi
        wd = wd + qdd[:, i : i + 1] * zi + np.cross(w, qd[:, i : i + 1] * zi)
        w = w_new
        R, p = _dh(q[:, i], *DH[i])
        o_new = oi + np.einsum("nij,nj->ni", Rw, p)  # p is in frame i-1 coordinates
        Rw = np.einsum("nij,njk->nik", Rw, R)
        a_o = a_o + np.cross(wd, o_new - oi) + np.cross(w, np.cross(w, o_new - oi))
        c = o_new + np.einsum("nij,j->ni", Rw, COM[i])
        a_c = a_o + np.cross(wd, c - o_new) + np.cross(w, np.cross(w, c - o_new))
        Iw = np.einsum("nij,j,nkj->nik", Rw, INERTIA[i], Rw)
        F.append(MASS[i] * a_c)
        Iwd = np.einsum("nij,nj->ni", Iw, wd)
        Nm.append(Iwd + np.cross(w, np.einsum("nij,nj->ni", Iw, w)))
        zs.append(zi)
        os_.append(oi)
        cs.append(c)
        z = Rw[:, :, 2]
        o = o_new
    tau = np.zeros((N, 7))
    f = np.zeros((N, 3))
    n = np.zeros((N, 3))
    o_next = o
    for i in range(6, -1, -1):
        # link i: frame origin os_[i] (its joint), force f_next from link i+1 applied at o_next
        f_next, n_next = f, n
        f = f_next + F[i]
        n = (n_next + Nm[i] + np.cross(cs[i] - os_[i], F[i])
             + np.cross(o_next - os_[i], f_next))  # fmt: skip
        tau[:, i] = np.einsum("ni,ni->n", zs[i], n)
        o_next = os_[i]
    return tau


def task_invdyn7(rng: np.random.Generator) -> dict[str, Any]:
    def draw(n: int) -> np.ndarray:
        return np.hstack([rng.uniform(-1.2, 1.2, (n, 7)), rng.uniform(-1.5, 1.5, (n, 7)),
                          rng.uniform(-5, 5, (n, 7))])  # fmt: skip

    Z, Zt = draw(6000), draw(2000)
    cols = [0, 1, 3]
    T = rigid_body_7dof(Z[:, :7], Z[:, 7:14], Z[:, 14:])[:, cols]
    Tt = rigid_body_7dof(Zt[:, :7], Zt[:, 7:14], Zt[:, 14:])[:, cols]
    T = T + 0.02 * np.std(T, axis=0) * rng.standard_normal(T.shape)
    scale = np.r_[np.full(7, 1.2), np.full(7, 1.5), np.full(7, 5.0)]
    return dict(X=Z, Y=T, Xt=Zt, Yt=Tt,
                hp=dict(init_D=1.0, w_gen=0.1, norm_in=scale, norm_out=np.std(T, axis=0)))  # fmt: skip


def task_hetero1(rng: np.random.Generator) -> dict[str, Any]:
    X = rng.uniform(-1, 1, (2000, 1))
    Y = np.sin(2 * np.pi * X) + (0.02 + 0.3 * X**2) * rng.standard_normal(X.shape)
    Xt = np.linspace(-1, 1, 401)[:, None]
    return dict(X=X, Y=Y, Xt=Xt, Yt=np.sin(2 * np.pi * Xt), hp=dict(init_D=25.0, w_gen=0.2))


TASKS: dict[str, Callable[[np.random.Generator], dict[str, Any]]] = {
    "cross2": task_cross2, "cross25": task_cross25, "smooth8": task_smooth8,
    "invdyn2": task_invdyn2, "invdyn7": task_invdyn7, "hetero1": task_hetero1,
    "cross_out": lambda rng: task_cross2(rng, outliers=5),
}  # fmt: skip


def run(task: dict[str, Any], **kw: Any) -> dict[str, Any]:
    X, Y = task["X"], task["Y"]
    m = LWPR(X.shape[1], Y.shape[1], **task["hp"], **kw)
    t0 = time.perf_counter()
    m.partial_fit(X, Y)
    sec = time.perf_counter() - t0
    P = m.predict(task["Xt"])
    miss = ~np.isfinite(P)
    P = np.where(miss, Y.mean(axis=0), P)
    Yt = task["Yt"]
    nm = float(np.mean(np.mean((P - Yt) ** 2, axis=0) / np.var(Yt, axis=0)))
    return dict(nmse=nm, rfs=list(m.n_rfs), seconds=sec, missing=float(miss.mean()))


ROBUST = 3.0  # the robust variant's residual threshold (RF error scales)
VARIANTS = {
    "reference": dict(rules="reference"),
    "motorlearn": dict(rules="motorlearn"),
    "robust": dict(rules="motorlearn", robust=ROBUST),
}


def variant(name: str) -> dict[str, Any]:
    """The constructor arguments of a variant: a name of VARIANTS, or ``robustT`` (this
    library's rules with robust = T, e.g. robust5)."""
    if name in VARIANTS:
        return VARIANTS[name]
    if name.startswith("robust"):
        return dict(rules="motorlearn", robust=float(name[len("robust"):]))
    raise SystemExit(f"--variants: unknown variant {name!r} (one of {sorted(VARIANTS)} or robustT)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    tasks = args.tasks.split(",")
    variants = args.variants.split(",")
    print(f"code {code_version()}; load {os.getloadavg()[0]:.1f}; seeds {args.seeds}")
    results: dict[str, dict[str, list]] = {}
    for name in tasks:
        results[name] = {v: [] for v in variants}
        for seed in range(args.seeds):
            task = TASKS[name](np.random.default_rng(seed))
            for v in variants:
                results[name][v].append(run(task, **variant(v)))
        row = [f"{name:10s}"]
        base = np.median([r["nmse"] for r in results[name][variants[0]]])
        for v in variants:
            nm = np.median([r["nmse"] for r in results[name][v]])
            rf = np.median([r["rfs"][0] for r in results[name][v]])
            row.append(f"{v}: {nm:.4f} ({nm / base:.2f}x, {rf:.0f} RFs)")
        print("  ".join(row), flush=True)
    if args.json:
        write_json(args.json, dict(code=code_version(), seeds=args.seeds, results=results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
