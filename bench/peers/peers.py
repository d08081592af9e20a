#!/usr/bin/env python3
"""Peer benchmark: SymPy (sympy.physics.mechanics), SymEngine and CasADi on the
models lagrangen handles, so lagrangen's own numbers can be put beside them.

Run it as `bench/peers/run [options]` (makes the venv, installs the pinned
requirements.txt, then runs this file). Options: see `--help`.

Models
  slider_crank   models/slider_crank.toml (Table 1 values read from the file):
                 one coordinate theta, crank disc, connecting rod, piston point
                 mass, gravity -y, viscous damping b on theta, inputs
                 u = [tau_u, f_g]; x = [theta, theta_dot].
  pendulum_N     planar N-link pendulum of uniform rods, absolute angles from
                 the downward vertical, y up, masses m_i and lengths l_i kept
                 as parameters (values 1 kg, 1 m), g = 9.81, input u = [tau1]
                 (a torque on rod 1, i.e. a generalized force on theta1 only);
                 x = [theta1..thetaN, theta1_dot..thetaN_dot].
  Parameters are always a run-time input p (an array, like the `Params`
  struct of lagrangen's generated code): slider_crank p = [m2, m3, m4, l2,
  l3, g, b]; pendulum_N p = [m1, l1, m2, l2, ..., mN, lN, g].

Every timing is wall clock (time.perf_counter, or clock_gettime in C) and
each derivation run happens in a fresh spawned process (cold SymPy caches,
like a fresh lagrangen process), with a per-stage timeout.

JSON written to --out (default bench/peers/out/peers.json):
{
  "versions": {"python", "sympy", "symengine", "casadi", "numpy", "gcc"},
  "machine":  {"uname": [...], "nproc", "cpu", "loadavg_start", "loadavg_end"},
  "repeat": R, "timeout_s": S, "budget_s": B, "gcc_flags": "...", "total_wall_s": T,
  "import_s": {"sympy.physics.mechanics" | "symengine" | "casadi": {"min", "median", "max", "runs"}},
  "notes": ["geometry checks", ...],
  "results": [
    {"model": "slider_crank" | "pendulum_N",
     "tool": "sympy-lagrange" | "sympy-kane" | "symengine" | "casadi"
             | "sympy-c" | "casadi-c" | "lambdify" | "check",
     "stage": "derive" | "rhs_jac" | "cse_c" | "file_to_code" | "codegen"
              | "symengine_derive" | "gcc_compile" | "lambdify"
              | "lambdify_call" | "sympy_c_ns" | "casadi_c_ns" | "sympy_c_portable_ns"
              | "casadi_c_portable_ns" | "agree"
              | "ground_truth",
     "what": "what exactly the stage contains",
     "unit": "s" | "ns/call",
     "min": .., "median": .., "max": .., "runs": [..],    # a measurement
     # or instead of / beside the numbers:
     "timeout": S          # one run exceeded S seconds (larger N skipped)
     "skipped": "reason"
     # extra keys where relevant: "from" (which derivation the code came
     # from), "calls" (calls per timed run), "flags", "agree",
     # "max_rel_err", "compared", "note"
    }, ...]
}
"""

import argparse
import json
import math
import os
import pickle
import platform
import queue
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time
import tomllib
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
BUILD = HERE / "build"
SLIDER_TOML = ROOT / "models" / "slider_crank.toml"
# Written by `lagrangen bench` (bench/peers/run runs it first).
PENDULUM_REF = ROOT / "bench" / "out" / "scratch" / "models" / "pendulum_4.toml"
GCC_FLAGS = ["-O3", "-march=x86-64-v3"]
# The portable build of the same C (no -march), beside lagrangen's portable Rust.
GCC_PORTABLE = ["-O3"]
G_PENDULUM = 9.81
SLIDER_P = ["m2", "m3", "m4", "l2", "l3", "g", "b"]
CHECK_TOL = 1e-9

WHAT = {
    ("sympy-lagrange", "derive"): "sympy.physics.mechanics: ReferenceFrame/Point/RigidBody/Particle, Lagrangian, "
    "LagrangesMethod(...).form_lagranges_equations(), mass_matrix_full and forcing_full",
    ("sympy-kane", "derive"): "sympy.physics.mechanics: frames, points (v2pt_theory), RigidBody, loads, "
    "KanesMethod(...).kanes_equations(), mass_matrix_full and forcing_full",
    ("rhs_jac", 1): "msubs of q(t), q'(t) to plain symbols; f = [qd, F/M] by symbolic division; "
    "f.jacobian(x) (2x2); no simplification",
    ("rhs_jac", 2): "msubs of q(t), q'(t) to plain symbols; Jacobian ingredients without inverting M: "
    "F.jacobian(x) (N x 2N) and dM/dq_k for every k (N^3 entries), as lagrangen's jacobian_x "
    "M^-1(d(Q-h)/dq - (dM/dq) qdd) uses them; no simplification",
    ("cse_c", 1): "sympy.cse + sympy.printing.c.ccode of rhs(x,u,p,xdot) (f = [qd, F/M]) and of "
    "jacobian_x(x,u,p,J), written to a .c file",
    ("cse_c", 2): "sympy.cse + ccode of rhs(x,u,p,xdot) (lower triangle of M(q) and F(q,qd,u), then a "
    "hand-written Cholesky solve loop in C) and of jac_parts(x,u,p,dM,dF) (the nonzero dM/dq_k and "
    "dF/dx from rhs_jac), written to a .c file",
    "file_to_code": "derive + rhs_jac + cse_c of the same run: from the mechanism to compilable C code",
    ("casadi", "derive"): "CasADi SX built directly (not from SymPy): body positions, velocities by jtimes, "
    "L = T - V, M = jacobian(gradient(L, qd), qd), F = Q + dL/dq - (d(dL/dqd)/dq) qd - dD/dqd, "
    "xdot = [qd; F/M] (N=1) or [qd; solve(M, F)] (symbolic QR), "
    "casadi.Function('rhs', [x, u, p], [xdot], {'cse': True})",
    ("casadi", "codegen"): "casadi.CodeGenerator('rhs_casadi.c', {with_header: True, main: False}).add(rhs); generate()",
    ("casadi", "file_to_code"): "CasADi derive + codegen of the same run",
    ("symengine", "symengine_derive"): "hand-written Euler-Lagrange with symengine: q, qd, qdd plain symbols, "
    "v = (dr/dq) qd, L = T - V, d/dt dL/dqd by the chain rule, residual, M = d residual/d qdd, "
    "F = -residual(qdd = 0); no simplification",
    "gcc_compile": "gcc -O3 -march=x86-64-v3 of driver.c + the generated rhs C (one run)",
    "sympy_c_ns": "ns per call of the SymPy-generated C rhs (gcc -O3 -march=x86-64-v3), over 1024 fixed "
    "pseudo-random states (theta in [-pi,pi], theta_dot in [-5,5], u in [-1,1]), parameters from an array p",
    "casadi_c_ns": "ns per call of the CasADi-generated C rhs through the casadi API "
    "(arg/res pointers, iw/w from rhs_work), same driver, states and flags as sympy_c_ns; p is an input",
    "sympy_c_portable_ns": "sympy_c_ns with the portable build (gcc -O3, no -march)",
    "casadi_c_portable_ns": "casadi_c_ns with the portable build (gcc -O3, no -march)",
    "lambdify": "sympy.lambdify(..., 'math', cse=True) of the rhs (N=1) or of M and F (N>1) (one run)",
    "lambdify_call": "ns per Python call of the lambdified rhs (N>1: lambdified M, F then numpy.linalg.solve), "
    "averaged over the calls of a run, states cycled from 1024 random states",
    "agree": "numerical agreement of all implementations at random states: normwise relative error "
    "max|a-b|/max|b| against the lambdified SymPy rhs, tolerance 1e-9",
    "ground_truth": "slider_crank: M(theta) against the hand formula m2 l2^2/2 + m3|dr_rod/dtheta|^2 + "
    "J_rod (dphi/dtheta)^2 + m4 (dx_p/dtheta)^2, and A21 = -245/6, A22 = -5/12 at theta = -pi/2",
}


def what(tool, stage, n):
    if (tool, stage) in WHAT:
        return WHAT[(tool, stage)]
    if (stage, 1 if n == 1 else 2) in WHAT:
        return WHAT[(stage, 1 if n == 1 else 2)]
    return WHAT.get(stage, stage)


# --------------------------------------------------------------------------
# Models: parameters and geometry (module-generic: sympy, symengine, casadi)
# --------------------------------------------------------------------------

def slider_param_values():
    doc = tomllib.loads(SLIDER_TOML.read_text())
    vals = {p["name"]: float(p["value"]) for p in doc["parameter"]}
    assert list(vals) == SLIDER_P, f"{SLIDER_TOML}: parameters {list(vals)} are not {SLIDER_P}"
    return [vals[k] for k in SLIDER_P]


def model_info(model):
    """(n, state names, input names, parameter names, parameter values)."""
    if model == "slider_crank":
        return 1, ["theta", "theta_dot"], ["tau_u", "f_g"], SLIDER_P, slider_param_values()
    n = int(model.split("_")[1])
    q = [f"theta{i + 1}" for i in range(n)]
    ps, pv = [], []
    for i in range(n):
        ps += [f"m{i + 1}", f"l{i + 1}"]
        pv += [1.0, 1.0]
    return n, q + [f"{s}_dot" for s in q], ["tau1"], ps + ["g"], pv + [G_PENDULUM]


def slider_bodies(th, P, mod):
    """Crank disc, rod, piston: dicts of m, J (about the CG, None = particle), x, y, angle."""
    s, c = mod.sin(th), mod.cos(th)
    l2, l3 = P["l2"], P["l3"]
    r = mod.sqrt(l3**2 - l2**2 * s**2)  # sqrt(beta)
    return [
        dict(name="crank", m=P["m2"], J=P["m2"] * l2**2 / 2, x=0 * th, y=0 * th, angle=th),
        dict(name="rod", m=P["m3"], J=P["m3"] * l3**2 / 12, x=l2 * c + r / 2, y=l2 * s / 2,
             angle=-mod.asin(l2 * s / l3)),
        dict(name="piston", m=P["m4"], J=None, x=l2 * c + r, y=0 * th, angle=None),
    ]


def pendulum_bodies(q, m, l, mod):
    out, x, y = [], 0, 0
    for i in range(len(q)):
        s, c = mod.sin(q[i]), mod.cos(q[i])
        out.append(dict(name=f"rod{i + 1}", m=m[i], J=m[i] * l[i]**2 / 12,
                        x=x + l[i] * s / 2, y=y - l[i] * c / 2, angle=q[i]))
        x, y = x + l[i] * s, y - l[i] * c
    return out


# --------------------------------------------------------------------------
# SymPy mechanics derivations
# --------------------------------------------------------------------------

def sympy_slider_lagrange():
    import sympy as sp
    import sympy.physics.mechanics as me
    th = me.dynamicsymbols("theta")
    thd = th.diff()
    P = {k: sp.Symbol(k, positive=True) for k in SLIDER_P}
    tau_u, f_g = sp.symbols("tau_u f_g")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    parts, V, pts, frames = [], 0, {}, {}
    for b in slider_bodies(th, P, sp):
        G = O.locatenew(b["name"] + "_G", b["x"] * N.x + b["y"] * N.y)
        G.set_vel(N, G.pos_from(O).dt(N))
        pts[b["name"]] = G
        if b["J"] is None:
            parts.append(me.Particle(b["name"], G, b["m"]))
        else:
            A = N.orientnew(b["name"] + "_frame", "Axis", [b["angle"], N.z])
            frames[b["name"]] = A
            parts.append(me.RigidBody(b["name"], G, A, b["m"], (me.inertia(A, 0, 0, b["J"]), G)))
        V += b["m"] * P["g"] * b["y"]
    L = sum(p.kinetic_energy(N) for p in parts) - V
    # tau_u and the viscous torque -b*theta' on the crank (the Rayleigh term 1/2 b theta'^2),
    # f_g on the piston along -x.
    loads = [(frames["crank"], (tau_u - P["b"] * thd) * N.z), (pts["piston"], -f_g * N.x)]
    lm = me.LagrangesMethod(L, [th], forcelist=loads, frame=N)
    lm.form_lagranges_equations()
    lm.mass_matrix_full, lm.forcing_full
    subs = {thd: sp.Symbol("theta_dot"), th: sp.Symbol("theta")}
    return dict(M=lm.mass_matrix, F=lm.forcing, subs=subs,
                x=[sp.Symbol("theta"), sp.Symbol("theta_dot")], u=[tau_u, f_g], p=[P[k] for k in SLIDER_P])


def _pendulum_common(n):
    import sympy as sp
    import sympy.physics.mechanics as me
    q = me.dynamicsymbols(f"theta1:{n + 1}")
    m = sp.symbols(f"m1:{n + 1}", positive=True)
    l = sp.symbols(f"l1:{n + 1}", positive=True)
    m, l = list(m), list(l)
    g, tau1 = sp.Symbol("g", positive=True), sp.Symbol("tau1")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    p = []
    for i in range(n):
        p += [m[i], l[i]]
    xs = [sp.Symbol(f"theta{i + 1}") for i in range(n)]
    xs += [sp.Symbol(f"theta{i + 1}_dot") for i in range(n)]
    return q, m, l, g, tau1, N, O, p + [g], xs


def _pendulum_chain(n, q, m, l, g, N, O, speeds=None):
    import sympy.physics.mechanics as me
    bodies, frames, P = [], [], O
    for i in range(n):
        A = N.orientnew(f"A{i + 1}", "Axis", [q[i], N.z])
        if speeds is not None:
            A.set_ang_vel(N, speeds[i] * N.z)
        frames.append(A)
        G = P.locatenew(f"G{i + 1}", -l[i] / 2 * A.y)  # -A.y = (sin q, -cos q)
        G.v2pt_theory(P, N, A)
        Pn = P.locatenew(f"P{i + 1}", -l[i] * A.y)
        Pn.v2pt_theory(P, N, A)
        bodies.append(me.RigidBody(f"rod{i + 1}", G, A, m[i], (me.inertia(A, 0, 0, m[i] * l[i]**2 / 12), G)))
        P = Pn
    return bodies, frames


def sympy_pendulum_lagrange(n):
    import sympy.physics.mechanics as me
    q, m, l, g, tau1, N, O, p, xs = _pendulum_common(n)
    bodies, frames = _pendulum_chain(n, q, m, l, g, N, O)
    V = sum(b.mass * g * b.masscenter.pos_from(O).dot(N.y) for b in bodies)
    L = sum(b.kinetic_energy(N) for b in bodies) - V
    lm = me.LagrangesMethod(L, q, forcelist=[(frames[0], tau1 * N.z)], frame=N)
    lm.form_lagranges_equations()
    lm.mass_matrix_full, lm.forcing_full
    subs = {q[i].diff(): xs[n + i] for i in range(n)}
    subs.update({q[i]: xs[i] for i in range(n)})
    return dict(M=lm.mass_matrix, F=lm.forcing, subs=subs, x=xs, u=[tau1], p=p)


def sympy_pendulum_kane(n):
    import sympy.physics.mechanics as me
    q, m, l, g, tau1, N, O, p, xs = _pendulum_common(n)
    u = me.dynamicsymbols(f"omega1:{n + 1}")
    bodies, frames = _pendulum_chain(n, q, m, l, g, N, O, speeds=u)
    loads = [(b.masscenter, -b.mass * g * N.y) for b in bodies] + [(frames[0], tau1 * N.z)]
    kd = [q[i].diff() - u[i] for i in range(n)]
    km = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    km.kanes_equations(bodies, loads)
    km.mass_matrix_full, km.forcing_full
    subs = {u[i]: xs[n + i] for i in range(n)}
    subs.update({q[i].diff(): xs[n + i] for i in range(n)})
    subs.update({q[i]: xs[i] for i in range(n)})
    return dict(M=km.mass_matrix, F=km.forcing, subs=subs, x=xs, u=[tau1], p=p)


# --------------------------------------------------------------------------
# C code from SymPy expressions
# --------------------------------------------------------------------------

def _c_unpack(xs, us, ps):
    out = []
    for arr, syms in (("x", xs), ("u", us), ("p", ps)):
        for i, s in enumerate(syms):
            out.append(f"    const double {s} = {arr}[{i}];")
    return out


def _c_cse_block(exprs):
    import sympy as sp
    from sympy.printing.c import ccode
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("t"))
    lines = [f"    const double {s} = {ccode(e, standard='c99')};" for s, e in repl]
    return lines, [ccode(e, standard="c99") for e in red]


CHOLESKY_C = """\
    /* M = L L^T (Cholesky, in place in the lower triangle), then L y = F, L^T z = y */
    for (int j = 0; j < N; ++j) {
        double d = M[j][j];
        for (int k = 0; k < j; ++k) d -= M[j][k] * M[j][k];
        d = sqrt(d);
        M[j][j] = d;
        for (int i = j + 1; i < N; ++i) {
            double s = M[i][j];
            for (int k = 0; k < j; ++k) s -= M[i][k] * M[j][k];
            M[i][j] = s / d;
        }
    }
    for (int i = 0; i < N; ++i) {
        double s = F[i];
        for (int k = 0; k < i; ++k) s -= M[i][k] * F[k];
        F[i] = s / M[i][i];
    }
    for (int i = N - 1; i >= 0; --i) {
        double s = F[i];
        for (int k = i + 1; k < N; ++k) s -= M[k][i] * F[k];
        F[i] = s / M[i][i];
    }
"""


def c_source(n, xs, us, ps, M, F, f1=None, J1=None, dF=None, dM=None):
    """The C file: rhs(x,u,p,xdot) and jacobian_x (N=1) or jac_parts (N>1)."""
    sig = "(const double *x, const double *u, const double *p"
    out = ["/* generated by bench/peers/peers.py from SymPy expressions */", "#include <math.h>", ""]
    out.append(f"void rhs{sig}, double *xdot) {{")
    out += _c_unpack(xs, us, ps)
    if n == 1:
        lines, red = _c_cse_block([f1])
        out += lines
        out += [f"    xdot[0] = {xs[1]};", f"    xdot[1] = {red[0]};", "}", ""]
        out.append(f"void jacobian_x{sig}, double *J) {{")
        out += _c_unpack(xs, us, ps)
        lines, red = _c_cse_block([J1[i, j] for i in range(2) for j in range(2)])
        out += lines
        out += [f"    J[{k}] = {e};" for k, e in enumerate(red)]
        out += ["}", ""]
        return "\n".join(out)
    idx = [(i, j) for i in range(n) for j in range(i + 1)]
    lines, red = _c_cse_block([M[i, j] for i, j in idx] + [F[i] for i in range(n)])
    out += lines
    out += [f"    enum {{ N = {n} }};", "    double M[N][N], F[N];"]
    out += [f"    M[{i}][{j}] = {red[k]};" for k, (i, j) in enumerate(idx)]
    out += [f"    F[{i}] = {red[len(idx) + i]};" for i in range(n)]
    out.append(CHOLESKY_C)
    out += [f"    xdot[{i}] = {xs[n + i]};" for i in range(n)]
    out += [f"    xdot[{n + i}] = F[{i}];" for i in range(n)]
    out += ["}", ""]
    # Jacobian ingredients: dM[k][i][j] = dM_ij/dq_k (i >= j), dF[i][j] = dF_i/dx_j
    nz = [(f"dM[{(k * n + i) * n + j}]", dM[k][i, j]) for k in range(n) for i, j in idx if dM[k][i, j] != 0]
    nz += [(f"dF[{i * 2 * n + j}]", dF[i, j]) for i in range(n) for j in range(2 * n) if dF[i, j] != 0]
    out.append(f"void jac_parts{sig}, double *dM, double *dF) {{")
    out += _c_unpack(xs, us, ps)
    out += [f"    for (int k = 0; k < {n * n * n}; ++k) dM[k] = 0.0;",
            f"    for (int k = 0; k < {2 * n * n}; ++k) dF[k] = 0.0;"]
    lines, red = _c_cse_block([e for _, e in nz])
    out += lines
    out += [f"    {lhs} = {e};" for (lhs, _), e in zip(nz, red)]
    out += ["}", ""]
    return "\n".join(out)


def cfg_header(model):
    n, xs, us, ps, pv = model_info(model)
    vals = ", ".join(repr(float(v)) for v in pv)
    return (f"/* {model}: p = [{', '.join(ps)}] */\n#define NQ {n}\n#define NU {len(us)}\n#define NP {len(ps)}\n"
            f"static const double PARAMS[NP] = {{{vals}}};\n")


# --------------------------------------------------------------------------
# Child jobs (run in spawned processes; report through emit)
# --------------------------------------------------------------------------

class Stages:
    def __init__(self, emit):
        self.emit = emit

    def run(self, name, fn):
        self.emit("start", name)
        t = time.perf_counter()
        r = fn()
        dt = time.perf_counter() - t
        self.emit("done", name, dt)
        return r, dt


def job_sympy(emit, model, method, save):
    import sympy as sp
    import sympy.physics.mechanics as me
    n = model_info(model)[0]
    st = Stages(emit)
    if model == "slider_crank":
        build = sympy_slider_lagrange
    else:
        build = {"lagrange": sympy_pendulum_lagrange, "kane": sympy_pendulum_kane}[method]
        build = (lambda b: (lambda: b(n)))(build)
    d, t1 = st.run("derive", build)

    def rhs_jac():
        M = me.msubs(d["M"], d["subs"])
        F = me.msubs(d["F"], d["subs"])
        r = dict(M=M, F=F)
        x = d["x"]
        if n == 1:
            f = sp.Matrix([x[1], F[0] / M[0, 0]])
            r.update(f1=f[1], J1=f.jacobian(x))
        else:
            r.update(dF=F.jacobian(x), dM=[M.diff(x[k]) for k in range(n)])
        return r

    r, t2 = st.run("rhs_jac", rhs_jac)
    cpath = BUILD / model / f"sympy-{method}.c"

    def cse_c():
        src = c_source(n, d["x"], d["u"], d["p"], r["M"], r["F"], f1=r.get("f1"), J1=r.get("J1"),
                       dF=r.get("dF"), dM=r.get("dM"))
        cpath.write_text(src)
        return len(src)

    nbytes, t3 = st.run("cse_c", cse_c)
    emit("done", "file_to_code", t1 + t2 + t3)
    if save:
        with open(BUILD / model / f"sympy-{method}.pkl", "wb") as fh:
            pickle.dump(dict(n=n, x=d["x"], u=d["u"], p=d["p"], M=r["M"], F=r["F"], f1=r.get("f1"),
                             J1=r.get("J1")), fh)
        emit("info", "c_bytes", nbytes)


def job_symengine(emit, model, check_states, save):
    import numpy as np
    import symengine as se
    n, xnames, unames, pnames, pv = model_info(model)
    st = Stages(emit)

    def derive():
        q = [se.Symbol(s) for s in xnames[:n]]
        qd = [se.Symbol(s) for s in xnames[n:]]
        qdd = [se.Symbol(s + "_ddot") for s in xnames[:n]]
        u = [se.Symbol(s) for s in unames]
        P = {s: se.Symbol(s) for s in pnames}
        if model == "slider_crank":
            bodies = slider_bodies(q[0], P, se)
            xp = bodies[2]["x"]
            Q = [u[0] - u[1] * se.diff(xp, q[0])]  # f_g along -x at the piston (virtual work)
            D = P["b"] * qd[0]**2 / 2
        else:
            bodies = pendulum_bodies(q, [P[f"m{i + 1}"] for i in range(n)], [P[f"l{i + 1}"] for i in range(n)], se)
            Q = [u[0]] + [0] * (n - 1)
            D = se.Integer(0)
        g = P["g"]

        def rate(e):
            e = se.sympify(e)
            return sum((se.diff(e, q[k]) * qd[k] for k in range(n)), se.Integer(0))

        T, V = se.Integer(0), se.Integer(0)
        for b in bodies:
            T += b["m"] * (rate(b["x"])**2 + rate(b["y"])**2) / 2
            if b["J"] is not None:
                T += b["J"] * rate(b["angle"])**2 / 2
            V += b["m"] * g * b["y"]
        L = T - V
        res = []
        for i in range(n):
            pL = se.diff(L, qd[i])
            ddt = sum((se.diff(pL, q[k]) * qd[k] + se.diff(pL, qd[k]) * qdd[k] for k in range(n)), se.Integer(0))
            res.append(ddt - se.diff(L, q[i]) + se.diff(D, qd[i]) - Q[i])
        M = [[se.diff(res[i], qdd[j]) for j in range(n)] for i in range(n)]
        zero = {s: 0 for s in qdd}
        F = [-res[i].subs(zero) for i in range(n)]
        return dict(M=M, F=F, x=q + qd, u=u, p=[P[s] for s in pnames])

    d, _ = st.run("symengine_derive", derive)
    if save:
        args = d["x"] + d["u"] + d["p"]
        fn = se.Lambdify(args, [e for row in d["M"] for e in row] + d["F"])
        vals = []
        for x, u in check_states:
            v = np.array(fn(list(x) + list(u) + pv), dtype=float).ravel()
            Mv, Fv = v[:n * n].reshape(n, n), v[n * n:]
            vals.append(list(x[n:]) + list(np.linalg.solve(Mv, Fv)))
        emit("info", "check", vals)
        if model == "slider_crank":
            th, w = d["x"]
            f = d["F"][0] / d["M"][0][0]
            at = {th: -math.pi / 2, w: 0.0, d["u"][0]: 0.0, d["u"][1]: 0.0}
            at.update(dict(zip(d["p"], pv)))
            A = [float(se.diff(f, v).subs(at)) for v in (th, w)]
            Ms = [float(d["M"][0][0].subs({**at, th: t})) for t in SLIDER_M_THETAS]
            emit("info", "slider", dict(A2=A, M=Ms))


SLIDER_M_THETAS = [-2.5, -math.pi / 2, -0.3, 0.0, 0.7, 2.0, 3.0]


def casadi_equations(model):
    """CasADi SX of the model's equations: (x, u, p, M, xdot), xdot = [qd; M^-1 F]."""
    import casadi as ca
    n, xnames, unames, pnames, pv = model_info(model)
    q = ca.SX.sym("q", n)
    qd = ca.SX.sym("qd", n)
    x = ca.vertcat(q, qd)
    u = ca.SX.sym("u", len(unames))
    p = ca.SX.sym("p", len(pnames))
    P = {s: p[i] for i, s in enumerate(pnames)}
    if model == "slider_crank":
        bodies = slider_bodies(q[0], P, ca)
        Q = u[0] - u[1] * ca.jacobian(bodies[2]["x"], q)  # f_g along -x at the piston
        D = P["b"] * qd[0]**2 / 2
    else:
        bodies = pendulum_bodies([q[i] for i in range(n)], [P[f"m{i + 1}"] for i in range(n)],
                                 [P[f"l{i + 1}"] for i in range(n)], ca)
        Q = ca.vertcat(u[0], ca.SX.zeros(n - 1, 1))
        D = ca.SX(0)
    T, V = ca.SX(0), ca.SX(0)
    for b in bodies:
        T += b["m"] * (ca.jtimes(b["x"], q, qd)**2 + ca.jtimes(b["y"], q, qd)**2) / 2
        if b["J"] is not None:
            T += b["J"] * ca.jtimes(b["angle"], q, qd)**2 / 2
        V += b["m"] * P["g"] * b["y"]
    L = T - V
    dLdqd = ca.gradient(L, qd)
    M = ca.jacobian(dLdqd, qd)
    F = Q + ca.gradient(L, q) - ca.mtimes(ca.jacobian(dLdqd, q), qd) - ca.gradient(D, qd)
    qdd = F / M if n == 1 else ca.solve(M, F)
    return x, u, p, M, ca.vertcat(qd, qdd)


def job_casadi(emit, model, check_states, save):
    import casadi as ca
    import numpy as np
    n, xnames, unames, pnames, pv = model_info(model)
    st = Stages(emit)

    def derive():
        x, u, p, _, xdot = casadi_equations(model)
        return ca.Function("rhs", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"], {"cse": True}), x, xdot, u, p

    (f, x, xdot, u, p), t1 = st.run("derive", derive)
    cdir = BUILD / model / "casadi"

    def codegen():
        cg = ca.CodeGenerator("rhs_casadi.c", {"with_header": True, "main": False})
        cg.add(f)
        cg.generate(str(cdir) + "/")

    _, t2 = st.run("codegen", codegen)
    emit("done", "file_to_code", t1 + t2)
    if save:
        vals = [list(np.array(f(xx, uu, pv)).ravel()) for xx, uu in check_states]
        emit("info", "check", vals)
        if model == "slider_crank":
            Af = ca.Function("A", [x, u, p], [ca.jacobian(xdot, x)])
            A = np.array(Af([-math.pi / 2, 0.0], [0.0, 0.0], pv))
            emit("info", "slider", dict(A2=[float(A[1, 0]), float(A[1, 1])]))


def job_lambdify(emit, model, method, check_states, calls, repeat):
    import numpy as np
    import sympy as sp
    n, _, _, _, pv = model_info(model)
    with open(BUILD / model / f"sympy-{method}.pkl", "rb") as fh:
        d = pickle.load(fh)
    st = Stages(emit)

    def make():
        if n == 1:
            return sp.lambdify([d["x"], d["u"], d["p"]], [d["x"][1], d["f1"]], "math", cse=True)
        mf = sp.lambdify([d["x"], d["u"], d["p"]], (list(d["M"]), list(d["F"])), "math", cse=True)
        solve, array = np.linalg.solve, np.array

        def rhs(x, u, p):
            Mv, Fv = mf(x, u, p)
            return list(x[n:]) + solve(array(Mv).reshape(n, n), array(Fv)).tolist()
        return rhs

    rhs, _ = st.run("lambdify", make)
    emit("info", "check", [list(map(float, rhs(list(x), list(u), pv))) for x, u in check_states])
    if model == "slider_crank":
        Jf = sp.lambdify([d["x"], d["u"], d["p"]], d["J1"].tolist(), "math")
        J = Jf([-math.pi / 2, 0.0], [0.0, 0.0], pv)
        Mf = sp.lambdify([d["x"], d["p"]], d["M"][0, 0], "math")
        emit("info", "slider", dict(A2=[float(J[1][0]), float(J[1][1])],
                                   M=[float(Mf([t, 0.0], pv)) for t in SLIDER_M_THETAS]))
    if calls <= 0:
        return
    rng = random.Random(1)
    states = [random_state(rng, n, len(d["u"])) for _ in range(1024)]
    emit("start", "lambdify_call")
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        for k in range(calls):
            x, u = states[k & 1023]
            rhs(x, u, pv)
        runs.append((time.perf_counter() - t) / calls * 1e9)
    emit("done", "lambdify_call", runs)


def random_state(rng, n, nu):
    x = [rng.uniform(-math.pi, math.pi) for _ in range(n)] + [rng.uniform(-5, 5) for _ in range(n)]
    return x, [rng.uniform(-1, 1) for _ in range(nu)]


JOBS = {"sympy": job_sympy, "symengine": job_symengine, "casadi": job_casadi, "lambdify": job_lambdify}


def _child_main(q, job, kwargs):
    def emit(*msg):
        q.put(msg)
    try:
        (JOBS[job] if isinstance(job, str) else job)(emit, **kwargs)
        q.put(("end",))
    except BaseException:
        q.put(("error", traceback.format_exc()))


def run_child(job, kwargs, timeout):
    """Run a job (a name in JOBS, or a module-level function) in a spawned process. Returns (stage -> seconds or list, info, timed_out_stage, error)."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    qu = ctx.Queue()
    proc = ctx.Process(target=_child_main, args=(qu, job, kwargs), daemon=True)
    proc.start()
    done, info, cur, err, timed_out = {}, {}, "(start-up)", None, None
    t_mark = time.monotonic()
    while True:
        left = timeout - (time.monotonic() - t_mark)
        if left <= 0:
            timed_out = cur
            break
        try:
            msg = qu.get(timeout=min(left, 1.0))
        except queue.Empty:
            if not proc.is_alive() and qu.empty():
                err = f"child exited with code {proc.exitcode} during {cur}"
                break
            continue
        kind = msg[0]
        if kind == "start":
            cur, t_mark = msg[1], time.monotonic()
        elif kind == "done":
            done[msg[1]] = msg[2]
            cur, t_mark = f"(after {msg[1]})", time.monotonic()
        elif kind == "info":
            info[msg[1]] = msg[2]
        elif kind == "end":
            break
        elif kind == "error":
            err = msg[1]
            break
    if proc.is_alive() and (timed_out or err):
        proc.kill()
    proc.join(10)
    if proc.is_alive():
        proc.kill()
        proc.join()
    return done, info, timed_out, err


# --------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------

class Results:
    def __init__(self, args):
        self.args = args
        self.items = []

    def add(self, model, tool, stage, runs=None, unit="s", **extra):
        n = model_info(model)[0]
        it = dict(model=model, tool=tool, stage=stage, what=extra.pop("what", None) or what(tool, stage, n),
                  unit=unit)
        if runs:
            it.update(min=min(runs), median=statistics.median(runs), max=max(runs), runs=runs)
        it.update(extra)
        self.items.append(it)
        return it

    def skip(self, model, tool, stages, reason):
        for s in stages:
            self.add(model, tool, s, skipped=reason)


def run_series(res, args, model, tool, job, kwargs, stages, units=None):
    """Repeat a child job args.repeat times (fresh process each; first run saves artifacts).
    Returns (ok, info of the first run, timed-out stage or None)."""
    units = units or {}
    runs = {s: [] for s in stages}
    first_info, timed, error, spent = None, None, None, 0.0
    note = None
    for r in range(args.repeat):
        kw = dict(kwargs)
        if "save" in kw:
            kw["save"] = r == 0
        t0 = time.monotonic()
        done, info, timed, error = run_child(job, kw, args.timeout)
        spent += time.monotonic() - t0
        for s, v in done.items():
            if s in runs:
                runs[s] += v if isinstance(v, list) else [v]
        if r == 0:
            first_info = info
        if timed or error:
            break
        if spent >= args.budget and r + 1 < args.repeat:
            note = f"stopped after {r + 1} run(s): the series used {spent:.0f} s >= budget {args.budget:.0f} s"
            break
    for s in stages:
        extra = {}
        if note and runs[s]:
            extra["note"] = note
        if timed and (timed == s or (s == "file_to_code" and timed in stages and not runs[s])):
            extra["timeout"] = args.timeout
        elif timed and not runs[s]:
            extra["skipped"] = f"not reached (timeout in {timed})"
        elif error and not runs[s]:
            extra["skipped"] = "error: " + error.strip().splitlines()[-1]
        elif not runs[s]:
            extra["skipped"] = "not reached"
        res.add(model, tool, s, runs[s], unit=units.get(s, "s"), **extra)
    if error:
        print(f"  !! {tool} {model}: error:\n{error}", file=sys.stderr)
    return not (timed or error), first_info or {}, timed


def gcc_version():
    try:
        return subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except Exception as e:  # noqa: BLE001
        return f"unavailable: {e}"


def run_group(cmd, timeout):
    """subprocess.run(cmd, capture_output=True, text=True, timeout=timeout) in a process group of its
    own, killed whole on a timeout: gcc's cc1 would otherwise go on compiling after gcc is killed."""
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          start_new_session=True) as p:
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            raise
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)


def compile_driver(model, name, csrc, casadi_dir=None, timeout=600, portable=False):
    """The driver of `csrc`, built with GCC_FLAGS (drv_<name>) or GCC_PORTABLE (drv_<name>_portable)."""
    mdir = BUILD / model
    (mdir / "cfg.h").write_text(cfg_header(model))
    exe = mdir / (f"drv_{name}_portable" if portable else f"drv_{name}")
    cmd = ["gcc", *(GCC_PORTABLE if portable else GCC_FLAGS), "-include", str(mdir / "cfg.h")]
    if casadi_dir:
        cmd += ["-DUSE_CASADI", "-I", str(casadi_dir)]
    cmd += ["-o", str(exe), str(HERE / "driver.c"), str(csrc), "-lm"]
    t = time.perf_counter()
    p = run_group(cmd, timeout)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"gcc failed ({' '.join(cmd)}):\n{p.stderr[-3000:]}")
    return exe, dt, " ".join(cmd)


def portable_driver(res, args, model, tool, stage, name, csrc, casadi_dir, check_states, checks, **extra):
    """Builds, checks (into `checks`) and times the portable driver of `csrc`; records `stage`."""
    try:
        exe, _, cmd = compile_driver(model, name, csrc, casadi_dir=casadi_dir, timeout=args.timeout * 5, portable=True)
    except (RuntimeError, subprocess.TimeoutExpired) as e:
        res.add(model, tool, stage, skipped=str(e)[:500], **extra)
        return
    checks[f"{tool} portable"] = driver_check(exe, check_states)
    print(f"  {tool} portable timing ...", flush=True)
    ns, calls = bench_driver(exe, args)
    res.add(model, tool, stage, ns, unit="ns/call", calls=calls, flags=" ".join(GCC_PORTABLE), **extra)


def bench_driver(exe, args):
    """ns per call over args.repeat runs; >= args.c_calls calls per run, fewer (>= 1e5) if a run
    would take longer than args.c_max_run seconds."""
    def go(calls, runs):
        p = subprocess.run([str(exe), "bench", str(calls), str(runs)], capture_output=True, text=True,
                           timeout=max(args.timeout, 60) * 4, check=True)
        ns = [float(l.split()[1]) for l in p.stdout.splitlines() if l.startswith("ns_per_call")]
        cpr = int([l for l in p.stdout.splitlines() if l.startswith("calls_per_run")][0].split()[1])
        return ns, cpr
    ns, _ = go(20480, 1)
    calls = args.c_calls
    if ns[0] * 1e-9 * calls > args.c_max_run:
        calls = max(100_000, int(args.c_max_run / (ns[0] * 1e-9)))
    return go(calls, args.repeat)


def driver_check(exe, states):
    inp = f"{len(states)}\n" + "\n".join(" ".join(repr(float(v)) for v in list(x) + list(u)) for x, u in states)
    p = subprocess.run([str(exe), "check"], input=inp, capture_output=True, text=True, timeout=60, check=True)
    return [list(map(float, l.split())) for l in p.stdout.strip().splitlines()]


def rel_err(a, b):
    worst = 0.0
    for va, vb in zip(a, b):
        scale = max(max(abs(v) for v in vb), 1e-300)
        e = max(abs(x - y) for x, y in zip(va, vb)) / scale
        worst = max(worst, e if math.isfinite(e) else math.inf)
    return float(worst)


# --------------------------------------------------------------------------
# Geometry checks against the mechanism files
# --------------------------------------------------------------------------

def _parse(expr, syms):
    import sympy as sp
    return sp.parse_expr(expr.replace("^", "**"), local_dict=syms)


def check_geometry(pendulum_ref):
    """The hand-coded geometry must be the one of the mechanism files."""
    import sympy as sp
    rng = random.Random(3)
    msgs = []
    doc = tomllib.loads(SLIDER_TOML.read_text())
    th = sp.Symbol("theta")
    P = {k: sp.Symbol(k, positive=True) for k in SLIDER_P}
    syms = dict(P, theta=th)
    syms["beta"] = _parse(doc["definition"][0]["expr"], syms)
    mine = {b["name"]: b for b in slider_bodies(th, P, sp)}

    def same(a, b, names):
        for _ in range(3):
            at = {s: rng.uniform(0.3, 1.0) for s in names}
            at[P["l3"]] = 3.0
            if abs(complex(sp.N((a - b).subs(at)))) > 1e-12:
                return False
        return True

    for b in doc["body"]:
        m = mine[b["name"]]
        for key, val in (("x", b["position"][0]), ("y", b["position"][1]), ("angle", b.get("angle")),
                         ("m", b["mass"]), ("J", b.get("inertia"))):
            if val is None:
                assert m[key] in (None, 0) or key == "J" and m["J"] is None, (b["name"], key)
                continue
            assert same(sp.sympify(m[key]), _parse(val, syms), list(P.values()) + [th]), \
                f"slider_crank geometry differs from {SLIDER_TOML}: body {b['name']} {key}"
    msgs.append(f"slider_crank geometry matches {SLIDER_TOML.relative_to(ROOT)}")
    if pendulum_ref.exists():
        doc = tomllib.loads(pendulum_ref.read_text())
        n = len(doc["coordinate"])
        q = [sp.Symbol(f"theta{i + 1}") for i in range(n)]
        m = [sp.Symbol(f"m{i + 1}", positive=True) for i in range(n)]
        l = [sp.Symbol(f"l{i + 1}", positive=True) for i in range(n)]
        syms = {str(s): s for s in q + m + l}
        for b, mb in zip(doc["body"], pendulum_bodies(q, m, l, sp)):
            for key, val in (("x", b["position"][0]), ("y", b["position"][1]), ("angle", b["angle"]),
                             ("m", b["mass"]), ("J", b["inertia"])):
                assert sp.expand(sp.sympify(mb[key]) - _parse(val, syms)) == 0, \
                    f"pendulum geometry differs from {pendulum_ref}: {b['name']} {key}"
        assert [p["value"] for p in doc["parameter"] if p["name"] == "g"] == [G_PENDULUM]
        msgs.append(f"pendulum geometry matches {pendulum_ref} (N={n})")
    else:
        msgs.append(f"{pendulum_ref} not found: pendulum geometry not checked against a mechanism file")
    return msgs


def slider_ground_truth(infos):
    """M(theta) against the hand formula; A21, A22 at theta = -pi/2. Raises on failure."""
    m2, m3, m4, l2, l3, g, b = slider_param_values()
    out = {}
    for th in SLIDER_M_THETAS:
        s, c = math.sin(th), math.cos(th)
        r = math.sqrt(l3**2 - l2**2 * s**2)
        dxr, dyr = -l2 * s - l2**2 * s * c / (2 * r), l2 * c / 2
        dphi = -l2 * c / r
        dxp = -l2 * s - l2**2 * s * c / r
        out[th] = m2 * l2**2 / 2 + m3 * (dxr**2 + dyr**2) + m3 * l3**2 / 12 * dphi**2 + m4 * dxp**2
    errs = {}
    for tool, info in infos.items():
        sl = info.get("slider")
        assert sl, f"slider_crank: no ground-truth values from {tool}"
        A21, A22 = sl["A2"]
        assert abs(A21 - (-245 / 6)) <= 1e-9 * 245 / 6, f"slider_crank {tool}: A21 = {A21!r}, expected -245/6"
        assert abs(A22 - (-5 / 12)) <= 1e-9 * 5 / 12, f"slider_crank {tool}: A22 = {A22!r}, expected -5/12"
        e = abs(A21 + 245 / 6) / (245 / 6)
        if "M" in sl:
            for th, mv in zip(SLIDER_M_THETAS, sl["M"]):
                rel = abs(mv - out[th]) / out[th]
                assert rel <= 1e-12, f"slider_crank {tool}: M({th}) = {mv!r}, hand formula {out[th]!r}"
                e = max(e, rel)
        errs[tool] = e
    return errs


# --------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------

def import_times(repeat):
    """Seconds to import each package in a fresh interpreter (outside every timed stage)."""
    out = {}
    for mod in ("sympy.physics.mechanics", "symengine", "casadi"):
        code = f"import time; t = time.perf_counter(); import {mod}; print(time.perf_counter() - t)"
        runs = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
                      .stdout) for _ in range(repeat)]
        out[mod] = dict(min=min(runs), median=statistics.median(runs), max=max(runs), runs=runs)
    return out


def fmt_val(it):
    if "median" in it:
        v, u = it["median"], it["unit"]
        if u == "s":
            s = f"{v:.4f} s" if v < 10 else f"{v:.1f} s"
            rng = f"[{it['min']:.4g}, {it['max']:.4g}]"
        else:
            s = f"{v:.1f} ns" if v < 1e5 else f"{v / 1000:.1f} us"
            rng = f"[{it['min']:.5g}, {it['max']:.5g}]"
        extra = " +timeout" if "timeout" in it else ""
        return s, f"{rng} n={len(it['runs'])}{extra}"
    if "timeout" in it:
        return f"> {it['timeout']:g} s", "timeout"
    if "skipped" in it:
        return "-", "skipped: " + it["skipped"]
    if "agree" in it:
        return ("ok" if it["agree"] else "DISAGREE"), f"max rel err {it['max_rel_err']:.2e}"
    return "", ""


def print_tables(data):
    items = data["results"]
    print()
    v = data["versions"]
    print(f"peer benchmark: sympy {v['sympy']}, symengine {v['symengine']}, casadi {v['casadi']}, "
          f"python {v['python']}, {v['gcc']}, flags {data['gcc_flags']}; median [min, max] over runs")
    w = [14, 15, 17, 12]
    print(f"{'model':<{w[0]}} {'tool':<{w[1]}} {'stage':<{w[2]}} {'median':>{w[3]}}  range")
    print("-" * 100)
    last = None
    for it in items:
        if last and it["model"] != last:
            print()
        last = it["model"]
        v, r = fmt_val(it)
        print(f"{it['model']:<{w[0]}} {it['tool']:<{w[1]}} {it['stage']:<{w[2]}} {v:>{w[3]}}  {r}")
    # pendulum pivot
    pend = sorted({it["model"] for it in items if it["model"].startswith("pendulum_")},
                  key=lambda m: int(m.split("_")[1]))
    if not pend:
        return
    cols = [("sympy-lagrange", "derive", "lag derive"), ("sympy-kane", "derive", "kane derive"),
            ("sympy-lagrange", "file_to_code", "lag f2c"), ("sympy-kane", "file_to_code", "kane f2c"),
            ("symengine", "symengine_derive", "symengine"), ("casadi", "file_to_code", "casadi f2c"),
            ("sympy-c", "sympy_c_ns", "sympy-c ns"), ("casadi-c", "casadi_c_ns", "casadi-c ns"),
            ("lambdify", "lambdify_call", "lambdify ns")]
    idx = {(it["model"], it["tool"], it["stage"]): it for it in items}
    print()
    print("pendulum_N, medians (s for derivations, ns/call for calls; '>' timeout, '-' skipped)")
    print(f"{'N':>3} " + " ".join(f"{c[2]:>12}" for c in cols))
    for m in pend:
        cells = []
        for tool, stage, _ in cols:
            it = idx.get((m, tool, stage))
            if it is None:
                cells.append("")
            elif "median" in it:
                v = it["median"]
                cells.append(f"{v:.4g}" if it["unit"] == "s" else f"{v:.1f}")
            elif "timeout" in it:
                cells.append(f">{it['timeout']:g}")
            else:
                cells.append("-")
        print(f"{m.split('_')[1]:>3} " + " ".join(f"{c:>12}" for c in cells))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(HERE / "out" / "peers.json"), help="JSON results file")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing (min/median/max)")
    ap.add_argument("--links", default="1,2,4,8,12,16,20", help="N-link pendulum sizes")
    ap.add_argument("--timeout", type=float, default=120.0,
                    help="seconds for one stage of one run; beyond: recorded as timeout, larger N skipped")
    ap.add_argument("--budget", type=float, default=30.0,
                    help="stop repeating a derivation series once it used this many seconds (>= 1 run)")
    ap.add_argument("--models", default="slider_crank,pendulum", help="slider_crank and/or pendulum")
    ap.add_argument("--c-calls", type=int, default=1_000_000, help="calls per timed C run")
    ap.add_argument("--c-max-run", type=float, default=2.0,
                    help="fewer C calls per run (>= 1e5) when a run would exceed this many seconds")
    ap.add_argument("--py-calls", type=int, default=10_000, help="calls per timed lambdify run")
    ap.add_argument("--lambdify-max-n", type=int, default=8,
                    help="time lambdify calls only up to this N (a call costs ~0.2-1 ms beyond; still checked)")
    ap.add_argument("--pendulum-ref", default=str(PENDULUM_REF),
                    help="lagrangen's pendulum mechanism file to check the geometry against")
    args = ap.parse_args()
    links = [int(s) for s in args.links.split(",") if s.strip()]
    wanted = set(args.models.split(","))

    import casadi
    import numpy
    import symengine
    import sympy
    cpu = ""
    try:
        cpu = [l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")][0]
    except Exception:  # noqa: BLE001
        pass
    data = dict(
        versions=dict(python=platform.python_version(), sympy=sympy.__version__, symengine=symengine.__version__,
                      casadi=casadi.__version__, numpy=numpy.__version__, gcc=gcc_version()),
        machine=dict(uname=list(platform.uname()), nproc=os.cpu_count(), cpu=cpu, loadavg_start=os.getloadavg()),
        repeat=args.repeat, timeout_s=args.timeout, budget_s=args.budget, gcc_flags=" ".join(GCC_FLAGS),
        notes=[], results=[])
    res = Results(args)
    data["results"] = res.items
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def save():
        out.write_text(json.dumps(data, indent=1) + "\n")

    data["import_s"] = import_times(args.repeat)
    print("import times (s, median):", {k: round(v["median"], 3) for k, v in data["import_s"].items()}, flush=True)
    for msg in check_geometry(Path(args.pendulum_ref)):
        print("geometry:", msg, flush=True)
        data["notes"].append(msg)

    models = (["slider_crank"] if "slider_crank" in wanted else []) + \
             ([f"pendulum_{n}" for n in links] if "pendulum" in wanted else [])
    dead = {}  # tool -> reason it is skipped for larger N
    failures = []
    t_all = time.monotonic()
    for model in models:
        n, xnames, unames, pnames, pv = model_info(model)
        mdir = BUILD / model
        if mdir.exists():
            shutil.rmtree(mdir)
        (mdir / "casadi").mkdir(parents=True)
        rng = random.Random(2024)
        check_states = [random_state(rng, n, len(unames)) for _ in range(6)]
        print(f"== {model} (N={n}) [{time.monotonic() - t_all:.0f} s]", flush=True)
        infos, sympy_ok = {}, []
        methods = ["lagrange"] if model == "slider_crank" else ["lagrange", "kane"]
        for method in methods:
            tool = f"sympy-{method}"
            stages = ["derive", "rhs_jac", "cse_c", "file_to_code"]
            if tool in dead:
                res.skip(model, tool, stages, dead[tool])
                continue
            print(f"  {tool} ...", flush=True)
            ok, info, timed = run_series(res, args, model, tool, "sympy", dict(model=model, method=method, save=True),
                                         stages)
            if ok:
                sympy_ok.append(method)
            else:
                dead[tool] = f"{tool} timed out or failed at a smaller N ({model})"
        for tool, job, stages in (("symengine", "symengine", ["symengine_derive"]),
                                  ("casadi", "casadi", ["derive", "codegen", "file_to_code"])):
            if tool in dead:
                res.skip(model, tool, stages, dead[tool])
                continue
            print(f"  {tool} ...", flush=True)
            ok, info, timed = run_series(res, args, model, tool, job,
                                         dict(model=model, check_states=check_states, save=True), stages)
            if ok:
                infos[tool] = info
            else:
                dead[tool] = f"{tool} timed out or failed at a smaller N ({model})"
        # compiled C
        checks = {}
        primary = "kane" if "kane" in sympy_ok else ("lagrange" if "lagrange" in sympy_ok else None)
        for method in sympy_ok:
            try:
                exe, dt, cmd = compile_driver(model, f"sympy-{method}", mdir / f"sympy-{method}.c",
                                              timeout=args.timeout * 5)
            except (RuntimeError, subprocess.TimeoutExpired) as e:
                res.add(model, "sympy-c", "gcc_compile", skipped=str(e)[:500], **{"from": f"sympy-{method}"})
                continue
            checks[f"sympy-c ({method})"] = driver_check(exe, check_states)
            if method == primary:
                res.add(model, "sympy-c", "gcc_compile", [dt], flags=cmd, **{"from": f"sympy-{method}"})
                print("  sympy-c timing ...", flush=True)
                ns, calls = bench_driver(exe, args)
                res.add(model, "sympy-c", "sympy_c_ns", ns, unit="ns/call", calls=calls, flags=" ".join(GCC_FLAGS),
                        **{"from": f"sympy-{method}"})
                portable_driver(res, args, model, "sympy-c", "sympy_c_portable_ns", f"sympy-{method}",
                                mdir / f"sympy-{method}.c", None, check_states, checks, **{"from": f"sympy-{method}"})
        if primary is None:
            res.add(model, "sympy-c", "sympy_c_ns", skipped="no SymPy derivation finished")
        if "casadi" in infos:
            cdir = mdir / "casadi"
            try:
                exe, dt, cmd = compile_driver(model, "casadi", cdir / "rhs_casadi.c", casadi_dir=cdir,
                                              timeout=args.timeout * 5)
                res.add(model, "casadi-c", "gcc_compile", [dt], flags=cmd)
                checks["casadi-c"] = driver_check(exe, check_states)
                print("  casadi-c timing ...", flush=True)
                ns, calls = bench_driver(exe, args)
                res.add(model, "casadi-c", "casadi_c_ns", ns, unit="ns/call", calls=calls, flags=" ".join(GCC_FLAGS),
                        what=WHAT["casadi_c_ns"] + " (p as an input)")
                portable_driver(res, args, model, "casadi-c", "casadi_c_portable_ns", "casadi", cdir / "rhs_casadi.c", cdir,
                                check_states, checks)
            except (RuntimeError, subprocess.TimeoutExpired) as e:
                res.add(model, "casadi-c", "casadi_c_ns", skipped=str(e)[:500])
        else:
            res.add(model, "casadi-c", "casadi_c_ns", skipped="CasADi derivation did not finish")
        # lambdify
        if primary and "lambdify" not in dead:
            print("  lambdify ...", flush=True)
            timing = n <= args.lambdify_max_n
            done, info, timed, err = run_child("lambdify", dict(model=model, method=primary, check_states=check_states,
                                                                calls=args.py_calls if timing else 0,
                                                                repeat=args.repeat), args.timeout)
            for st_, unit in (("lambdify", "s"), ("lambdify_call", "ns/call")):
                v = done.get(st_)
                extra = {"from": f"sympy-{primary}"}
                if v is None and st_ == "lambdify_call" and not timing and not (timed or err):
                    extra["skipped"] = (f"N > --lambdify-max-n {args.lambdify_max_n}: one call costs ~0.2-1 ms, "
                                        f"{args.py_calls} calls x {args.repeat} runs would take minutes")
                elif v is None:
                    if timed:
                        extra["timeout"] = args.timeout
                    else:
                        extra["skipped"] = "error: " + (err or "?").strip().splitlines()[-1]
                else:
                    extra["calls"] = args.py_calls if st_ == "lambdify_call" else 1
                res.add(model, "lambdify", st_, v if isinstance(v, list) else ([v] if v is not None else None),
                        unit=unit, **extra)
            if timed or err:
                dead["lambdify"] = f"lambdify timed out or failed at a smaller N ({model})"
                if err:
                    print(err, file=sys.stderr)
            if "check" in info:
                infos["lambdify"] = info
        elif primary:
            res.skip(model, "lambdify", ["lambdify", "lambdify_call"], dead["lambdify"])
        # agreement
        for tool in ("symengine", "casadi", "lambdify"):
            if tool in infos and "check" in infos[tool]:
                checks[tool if tool != "casadi" else "casadi (python)"] = infos[tool]["check"]
        ref_name = "lambdify" if "lambdify" in checks else next(iter(checks), None)
        if ref_name and len(checks) > 1:
            errs = {k: rel_err(v, checks[ref_name]) for k, v in checks.items() if k != ref_name}
            worst = max(errs.values())
            agree = bool(worst <= CHECK_TOL)
            res.add(model, "check", "agree", agree=agree, max_rel_err=worst, reference=ref_name, compared=errs,
                    states=len(check_states))
            if not agree:
                failures.append(f"{model}: implementations disagree: {errs}")
                print(f"  !! DISAGREE {model}: {errs}", file=sys.stderr)
        else:
            res.add(model, "check", "agree", skipped="fewer than two implementations finished")
        if model == "slider_crank":
            gt = {k: v for k, v in infos.items() if "slider" in v}
            errs = slider_ground_truth(gt)  # raises on a wrong derivation
            res.add(model, "check", "ground_truth", agree=True, max_rel_err=float(max(errs.values())),
                    compared={k: float(v) for k, v in errs.items()})
            print(f"  ground truth ok: {errs}", flush=True)
        save()
    data["total_wall_s"] = time.monotonic() - t_all
    data["machine"]["loadavg_end"] = os.getloadavg()
    save()
    print_tables(data)
    print(f"\nwrote {out} (total {data['total_wall_s']:.0f} s)")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
