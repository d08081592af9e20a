#!/usr/bin/env python3
"""Pinocchio, the reference rigid-body library, on lagrangen's N-link pendulum.

    python bench/peers/pinocchio.py [--links 1,2,4,8,12,16,20,32,50] [--repeat 5] [--out FILE]

Builds bench/peers/pinocchio_chain.cpp against the headers and libraries
that the `pin` and `cmeel-eigen` wheels ship (installed by
bench/peers/run from requirements.txt), twice: with `-O3 -march=x86-64-v3`
and portable `-O3`. For each N it first checks Pinocchio against the
closed form of the chain of uniform rods (below), at random states, masses
and lengths, then times `aba` (q̈, the peer of `rhs`), `crba` (the peer of
`mass_matrix`) and `computeABADerivatives` (the peer of
`rhs_and_jacobians`) in ns per call over 256 random states.

Closed form, absolute angles θ_i from the downward vertical, rod i of mass
m_i and length l_i (CG at its middle, J = m l²/12), a_ij = l_i l_j (m_j/2 +
Σ_{k>j} m_k) for i < j, a_ii = l_i² (m_i/3 + Σ_{k>i} m_k):

    M_ij = a_ij cos(θ_i − θ_j),
    h_i  = Σ_j a_ij sin(θ_i − θ_j) θ̇_j² + g l_i sin θ_i (m_i/2 + Σ_{k>i} m_k),
    M θ̈ + h = (τ1, 0, …, 0).

Writes JSON (default bench/out/pinocchio.json); compare.py puts it beside
lagrangen's generated code. Needs g++ and numpy.
"""

import argparse
import json
import math
import random
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BUILD = HERE / "build" / "pinocchio"
FLAGS = {"x86-64-v3": ["-O3", "-march=x86-64-v3"], "portable": ["-O3"]}
G = 9.81


def prefix():
    p = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    if not (p / "include" / "pinocchio").is_dir() or not (p / "include" / "eigen3").is_dir():
        sys.exit(f"pinocchio.py: no Pinocchio or Eigen headers under {p}: pip install pin cmeel-eigen (bench/peers/run does)")
    return p


def build(flags_name):
    p = prefix()
    BUILD.mkdir(parents=True, exist_ok=True)
    exe = BUILD / f"pinocchio_chain_{flags_name}"
    # The definitions Pinocchio's CMake target exports (its joint variant has
    # more types than boost's default limits). No PINOCCHIO_ENABLE_TEMPLATE_
    # INSTANTIATION: the algorithms are instantiated here, with these flags,
    # not taken precompiled from the library.
    defs = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30", "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
            "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
    cmd = ["g++", "-std=c++17", *FLAGS[flags_name], "-DNDEBUG", *defs, "-I", str(p / "include"), "-I", str(p / "include" / "eigen3"),
           "-o", str(exe), str(HERE / "pinocchio_chain.cpp"), "-L", str(p / "lib"), "-lpinocchio_default",
           f"-Wl,-rpath,{p / 'lib'}"]
    # Built already with the same command from the same source: reuse it
    # (a build takes minutes; the seconds of the last build are kept).
    stamp = exe.with_suffix(".cmd")
    src = HERE / "pinocchio_chain.cpp"
    if exe.exists() and stamp.exists() and exe.stat().st_mtime > src.stat().st_mtime:
        old_cmd, _, secs = stamp.read_text().partition("\n")
        if old_cmd == " ".join(cmd):
            return exe, float(secs or "nan"), " ".join(cmd)
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"pinocchio.py: g++ failed ({' '.join(cmd)}):\n{r.stderr[-4000:]}")
    secs = time.perf_counter() - t
    stamp.write_text(" ".join(cmd) + "\n" + repr(secs))
    return exe, secs, " ".join(cmd)


def closed_form(th, thd, tau1, m, l):
    n = len(th)
    below = [sum(m[j + 1:]) for j in range(n)]
    a = np.zeros((n, n))
    for i in range(n):
        a[i, i] = l[i] ** 2 * (m[i] / 3 + below[i])
        for j in range(i + 1, n):
            a[i, j] = a[j, i] = l[i] * l[j] * (m[j] / 2 + below[j])
    dth = np.subtract.outer(th, th)
    mm = a * np.cos(dth)
    h = (a * np.sin(dth)) @ (np.asarray(thd) ** 2) + G * np.asarray(l) * np.sin(th) * (np.asarray(m) / 2 + np.asarray(below))
    q = np.zeros(n)
    q[0] = tau1
    return np.linalg.solve(mm, q - h), mm


def check(exe, n, rng):
    m = [rng.uniform(0.5, 2.0) for _ in range(n)]
    l = [rng.uniform(0.2, 1.5) for _ in range(n)]
    states = [([rng.uniform(-math.pi, math.pi) for _ in range(n)], [rng.uniform(-2, 2) for _ in range(n)], rng.uniform(-1, 1))
              for _ in range(20)]
    inp = f"{len(states)}\n" + "\n".join(" ".join(repr(v) for v in th + thd + [tau]) for th, thd, tau in states)
    args = [str(exe), str(n), "check", "m=" + ",".join(map(repr, m)), "l=" + ",".join(map(repr, l))]
    out = subprocess.run(args, input=inp, capture_output=True, text=True, check=True).stdout.split("\n")
    worst_a, worst_m = 0.0, 0.0
    for (th, thd, tau), line in zip(states, out):
        v = np.array(list(map(float, line.split())))
        acc, mm = closed_form(np.array(th), thd, tau, m, l)
        worst_a = max(worst_a, np.max(np.abs(v[:n] - acc)) / max(np.max(np.abs(acc)), 1e-300))
        worst_m = max(worst_m, np.max(np.abs(v[n:].reshape(n, n) - mm)) / np.max(np.abs(mm)))
    return float(worst_a), float(worst_m)


def stats(v):
    v = sorted(v)
    return {"min": v[0], "median": v[len(v) // 2], "max": v[-1], "runs": v}


def bench(exe, n, repeat, calls):
    out = subprocess.run([str(exe), str(n), "bench", str(calls), str(repeat)], capture_output=True, text=True, check=True).stdout
    res = {}
    for line in out.splitlines():
        f = line.split()
        if f and f[0] in ("aba", "crba", "computeABADerivatives"):
            res[f[0]] = stats([float(x) for x in f[1:]])
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--links", default="1,2,4,8,12,16,20,32,50")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--calls", type=int, default=200_000, help="calls per timed run (at least the 256 states)")
    ap.add_argument("--out", default=str(HERE.parent / "out" / "pinocchio.json"))
    a = ap.parse_args()
    links = [int(s) for s in a.links.split(",") if s.strip()]
    import importlib.metadata as md
    data = {"versions": {"pin": md.version("pin"), "cmeel-eigen": md.version("cmeel-eigen"),
                         "gxx": subprocess.run(["g++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]},
            "builds": {}, "results": []}
    exes = {}
    for name in FLAGS:
        exe, secs, cmd = build(name)
        exes[name] = exe
        data["builds"][name] = {"seconds": secs, "command": cmd}
        print(f"pinocchio: built {name} in {secs:.1f} s", flush=True)
    rng = random.Random(2026)
    ok = True
    for n in links:
        err_a, err_m = check(exes["x86-64-v3"], n, rng)
        agree = err_a <= 1e-10 and err_m <= 1e-12
        ok &= agree
        row = {"model": f"pendulum_{n}", "n": n, "check": {"max_rel_err_qdd": err_a, "max_rel_err_mass": err_m, "agree": agree}}
        for name, exe in exes.items():
            # Fewer calls for large N, at least 4 passes over the states.
            calls = max(1024, a.calls // max(1, n // 4))
            row[name] = bench(exe, n, a.repeat, calls)
        data["results"].append(row)
        med = {k: v["median"] for k, v in row["x86-64-v3"].items()}
        print(f"pinocchio: N = {n}: agrees with the closed form ({err_a:.1e} in q̈, {err_m:.1e} in M); ns per call (v3) {med}", flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(data, indent=1) + "\n")
    if not ok:
        sys.exit("pinocchio.py: Pinocchio disagrees with the closed form of the chain (see the JSON)")


if __name__ == "__main__":
    main()
