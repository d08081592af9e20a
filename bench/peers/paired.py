#!/usr/bin/env python3
"""Interleaved rounds: lagrangen and a peer timed by turns, for the targets that noise decides.

    python3 bench/peers/paired.py [--rounds 8] [--links 1,2] [--out bench/out/paired.json]

On a shared machine one tool's cells can move by half between minutes, and
`bench/peers/run` times lagrangen minutes before its peers. Here each round
times both sides back to back, in alternating order (ABBA), so that a slow
minute costs both. Three comparisons:

- `equations`: the slider-crank derivation, `lagrangen bench` (its
  `equations` phase, median of 3 in-process runs) against the hand-written
  SymEngine derivation (peers.py's `symengine` job, median of 3 fresh
  processes; import excluded, as in peers.py).
- `file_to_code`: the slider crank's mechanism file to code, from the same
  `lagrangen bench`, against CasADi's (peers.py's `casadi` job: derive and
  C code generation), in the same rounds.
- `rhs`, `rhs_and_jacobians`, `mass_matrix`: ns per call of the generated
  functions (the scratch harnesses that `lagrangen bench` built, portable
  and x86-64-v3; one harness run per round gives all three) against the
  SymPy C and CasADi C drivers that peers.py (`rhs`) and jacobians.py
  (`rhs_jac`, `mass`) built, at the same instruction set: x86-64-v3
  against gcc -O3 -march=x86-64-v3, portable against gcc -O3 (the drivers
  named `…_portable`).

It reuses what `run` has built (bench/out/scratch/crates, bench/peers/build)
and so runs after it. Writes --out (JSON): for each comparison and tool, the
per-round values and their min / median / max, and for each pair the
per-round ratios (ours / theirs) with their min / median / max. Standard
library plus peers.py (for the SymEngine job and the C driver's calibration).
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))
import peers  # noqa: E402


def stats(v):
    return dict(min=min(v), median=statistics.median(v), max=max(v), runs=len(v), values=v)


def lagrangen_slider(exe, models, out):
    """The slider crank's `equations` phase and its whole file → code, s: medians of 3 runs of one `lagrangen bench`."""
    p = subprocess.run([str(exe), "bench", "--links", "1", "--repeat", "3", "--build-repeat", "0", "--models", str(models),
                        "--out", str(out)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       timeout=600)
    if p.returncode != 0:
        raise RuntimeError(f"lagrangen bench failed: {p.stderr[-2000:]}")
    pipe = {m["model"]: m for m in json.load(open(out / "lagrangen.json"))["pipeline"]}
    sc = pipe["slider_crank"]
    return dict(equations=sc["equations"]["median"], file_to_code=sc["total"]["median"])


def peer_job(job, stage, timeout):
    """A peers.py job on the slider crank, s: the median of `stage` over 3 fresh processes (import excluded)."""
    v = []
    for _ in range(3):
        done, _, timed, err = peers.run_child(job, dict(model="slider_crank", check_states=[], save=False), timeout)
        if timed or err:
            raise RuntimeError(f"{job} job: {timed or err}")
        v.append(done[stage])
    return statistics.median(v)


# The generated function, the harness line that times it, and the peers' C
# drivers that compute the same (the file name's tail after drv_<source>).
FUNCTIONS = {"rhs": ("rhs", ""), "rhs_and_jacobians": ("rhs_and_jacobians", "_rhs_jac"),
             "mass_matrix": ("mass_matrix", "_mass")}


def harness(exe):
    """ns per call of the generated functions: {function: median of the harness's 3 samples}."""
    p = subprocess.run([str(exe), "3"], capture_output=True, text=True, timeout=600, check=True)
    lines = {l.split()[0]: l.split()[1:] for l in p.stdout.splitlines() if l.split()}
    return {f: statistics.median(float(s) for s in lines[line]) for f, (line, _) in FUNCTIONS.items()}


def driver_rhs(exe, calls):
    """ns per call of a C driver's function: median of 3 runs of `calls` calls."""
    p = subprocess.run([str(exe), "bench", str(calls), "3"], capture_output=True, text=True, timeout=600, check=True)
    return statistics.median(float(l.split()[1]) for l in p.stdout.splitlines() if l.startswith("ns_per_call"))


def rounds(n, sides):
    """`n` rounds of `sides` (name -> callable), in ABBA order: round r runs them forward when r is even."""
    vals = {k: [] for k in sides}
    names = list(sides)
    for r in range(n):
        for k in (names if r % 2 == 0 else names[::-1]):
            vals[k].append(sides[k]())
    return vals


def paired(vals, ours, theirs):
    return {f"{o}/{t}": stats([a / b for a, b in zip(vals[o], vals[t])]) for o in ours for t in theirs}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=10, help="rounds of each comparison")
    ap.add_argument("--links", default="1,2", help="N-link pendulums for the rhs comparison (built by run)")
    ap.add_argument("--lagrangen", default=str(ROOT / "target" / "release" / "lagrangen"))
    ap.add_argument("--models", default="models", help="lagrangen bench's --models folder (from the repository root)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds for one SymEngine run")
    ap.add_argument("--out", default=str(ROOT / "bench" / "out" / "paired.json"))
    a = ap.parse_args()
    out = dict(rounds=a.rounds, started=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), equations={})
    with tempfile.TemporaryDirectory(prefix="lagrangen-paired-") as tmp:
        print(f"  slider crank (equations, file → code): {a.rounds} rounds", flush=True)
        vals = rounds(a.rounds, dict(lagrangen=lambda: lagrangen_slider(a.lagrangen, a.models, Path(tmp)),
                                     symengine=lambda: peer_job("symengine", "symengine_derive", a.timeout),
                                     casadi=lambda: peer_job("casadi", "file_to_code", a.timeout)))
        lg = vals.pop("lagrangen")
        ours = {k: [r[k] for r in lg] for k in ("equations", "file_to_code")}
        out["equations"]["slider_crank"] = dict(s=dict(lagrangen=stats(ours["equations"]), symengine=stats(vals["symengine"])),
                                                ratio=paired(dict(lagrangen=ours["equations"], **vals), ["lagrangen"], ["symengine"]))
        out["file_to_code"] = dict(slider_crank=dict(s=dict(lagrangen=stats(ours["file_to_code"]), casadi=stats(vals["casadi"])),
                                                     ratio=paired(dict(lagrangen=ours["file_to_code"], **vals), ["lagrangen"], ["casadi"])))
    models = ["slider_crank"] + [f"pendulum_{n.strip()}" for n in a.links.split(",") if n.strip()]
    for f in FUNCTIONS:
        out.setdefault(f, {})
    for model in models:
        crate = ROOT / "bench" / "out" / "scratch" / "crates" / model
        build = HERE / "build" / model
        sides = {"portable": crate / "target" / "release" / "scratch", "x86-64-v3": crate / "target-v3" / "release" / "scratch"}
        source = "drv_sympy-lagrange" if model == "slider_crank" else "drv_sympy-kane"
        drivers = {(f, tool + isa): build / (base + tail + isa) for f, (_, tail) in FUNCTIONS.items()
                   for tool, base in (("sympy-c", source if not tail else "drv_sympy-c"), ("casadi-c", "drv_casadi" if not tail else "drv_casadi-c"))
                   for isa in ("", "_portable")}
        missing = [str(p) for p in sides.values() if not p.exists()]
        absent = {f: [t for (g, t), p in drivers.items() if g == f and not p.exists()] for f in FUNCTIONS}
        drivers = {k: p for k, p in drivers.items() if p.exists()}
        if missing or not drivers:
            why = ", ".join(missing) if missing else "no C driver"
            for f in FUNCTIONS:
                out[f][model] = dict(skipped="not built (bench/peers/run builds them): " + why)
            continue
        print(f"  {', '.join(FUNCTIONS)} {model}: {a.rounds} rounds", flush=True)
        # Calls per C run: about 0.2 s at the speed of a first short run.
        calls = {k: max(1_000, int(0.2 / (driver_rhs(p, 2_000) * 1e-9))) for k, p in drivers.items()}
        fns = {k: (lambda p=p: harness(p)) for k, p in sides.items()}
        fns.update({k: (lambda p=p, c=calls[k]: driver_rhs(p, c)) for k, p in drivers.items()})
        vals = rounds(a.rounds, fns)
        for f in FUNCTIONS:
            ours = {k: [v[f] for v in vals[k]] for k in sides}
            theirs = {t: vals[(g, t)] for (g, t) in drivers if g == f}
            if not theirs:
                out[f][model] = dict(skipped="no C driver: " + ", ".join(absent[f]))
                continue
            both = dict(ours, **theirs)
            # Same instruction set: v3 against the v3 C, portable against the portable C.
            ratio = paired(both, ["x86-64-v3"], [t for t in theirs if not t.endswith("_portable")])
            ratio.update(paired(both, ["portable"], [t for t in theirs if t.endswith("_portable")]))
            out[f][model] = dict(ns={k: stats(v) for k, v in both.items()}, calls={t: calls[(f, t)] for t in theirs},
                                 absent=absent[f], ratio=ratio)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
