#!/usr/bin/env python3
"""Side-by-side tables of lagrangen and its peers, measured in the same run.

    python3 bench/peers/compare.py LAGRANGEN_JSON PEERS_JSON [--hand FILE] [--results bench/RESULTS.md]

LAGRANGEN_JSON is written by `lagrangen bench`, PEERS_JSON by peers.py, and
FILE (optional) is the output of `cargo bench -p lagrangen-generated` (for
the hand-written slider-crank rhs). --pinocchio, --paired and --jacobians add
the JSON of pinocchio.py, paired.py and jacobians.py. Prints the tables and the issue's
targets (PASS / FAIL) to stdout and writes them, with lagrangen's own
tables, to --results. Standard library only.
"""

import argparse
import datetime
import json
import platform
import re
import sys


def peer(results, model, tool, stage):
    for r in results:
        if r["model"] == model and r["tool"] == tool and r["stage"] == stage:
            return r
    return None


def fmt_s(r, scale=1.0, unit=""):
    if r is None:
        return "-"
    if "timeout" in r:
        return f"> {r['timeout']:.0f} s (timeout)"
    if "skipped" in r and "median" not in r:
        return "skipped"
    return f"{r['min'] * scale:.4g} / {r['median'] * scale:.4g} / {r['max'] * scale:.4g}{unit}"


def median(r):
    if r is None or "median" not in r:
        return None
    return r["median"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("lagrangen")
    ap.add_argument("peers")
    ap.add_argument("--hand", help="output of cargo bench -p lagrangen-generated")
    ap.add_argument("--results", help="write the Markdown here (e.g. bench/RESULTS.md)")
    ap.add_argument("--lagrangen-md", help="lagrangen's own tables (lagrangen.md) to include")
    ap.add_argument("--pinocchio", help="bench/out/pinocchio.json from pinocchio.py (optional)")
    ap.add_argument("--paired", help="bench/out/paired.json from paired.py (optional): interleaved rounds")
    ap.add_argument("--jacobians", help="bench/out/jacobians.json from jacobians.py (optional): the C peers of rhs_and_jacobians and mass_matrix")
    ap.add_argument("--pinocchio-lagrangen", help="a lagrangen.json to put beside Pinocchio (default: LAGRANGEN_JSON), for sizes the peers do not run")
    a = ap.parse_args()
    lg = json.load(open(a.lagrangen))
    pr = json.load(open(a.peers))
    res = pr["results"]
    pipe = {p["model"]: p for p in lg["pipeline"]}
    build = {b["model"]: b for b in lg.get("build", [])}

    out = []
    w = out.append
    w("## lagrangen beside SymPy, SymEngine and CasADi (same run)\n")
    w("min / median / max; lagrangen over %d runs, peers over up to %d (see bench/peers/README.md).\n" % (lg["repeat"], pr["repeat"]))
    w("### Mechanism file to code, s\n")
    w("| model | lagrangen | SymPy LagrangesMethod + cse + C | SymPy KanesMethod + cse + C | CasADi SX + C | speed-up vs Lagrange / Kane (medians) |")
    w("|---|---:|---:|---:|---:|---:|")
    for name, p in pipe.items():
        lt = p["total"]
        sl = peer(res, name, "sympy-lagrange", "file_to_code")
        sk = peer(res, name, "sympy-kane", "file_to_code")
        ca = peer(res, name, "casadi", "file_to_code")
        if sl is None and sk is None and ca is None:
            continue
        sp = []
        for r in (sl, sk):
            m = median(r)
            if m is not None:
                sp.append(f"{m / lt['median']:.0f}×")
            elif r is not None and "timeout" in r:
                sp.append(f"> {r['timeout'] / lt['median']:.0f}×")
            else:
                sp.append("-")
        w(f"| {name} | {fmt_s(lt)} | {fmt_s(sl)} | {fmt_s(sk)} | {fmt_s(ca)} | {' / '.join(sp)} |")
    w("")
    w("### The derivation alone, ms\n")
    w("lagrangen `equations`: parse excluded, from the model to M, h and Q (definitions, body Jacobians, ∂M/∂q, Coriolis terms, expansion). `derive + simplify`: all of its symbolic work, with every partial derivative the Jacobians need. SymEngine: a hand-written Euler–Lagrange derivation of M and F.\n")
    w("| model | lagrangen equations | lagrangen derive + simplify | SymEngine hand-written | SymPy LagrangesMethod derive | SymPy KanesMethod derive |")
    w("|---|---:|---:|---:|---:|---:|")
    for name, p in pipe.items():
        se = peer(res, name, "symengine", "symengine_derive")
        if se is None:
            continue
        eq = p.get("equations")
        ds = {k: p["derive"][k] + p["simplify"][k] for k in ("min", "median", "max")}
        w(f"| {name} | {fmt_s(eq, 1e3) if eq else '-'} | {fmt_s(ds, 1e3)} | {fmt_s(se, 1e3)} | {fmt_s(peer(res, name, 'sympy-lagrange', 'derive'), 1e3)} | {fmt_s(peer(res, name, 'sympy-kane', 'derive'), 1e3)} |")
    w("")
    w("### rhs, ns per call\n")
    w("lagrangen: the generated Rust in a scratch crate (release, 256 states), portable and with `-C target-cpu=x86-64-v3`; C: gcc %s and portable (gcc -O3), 1024 states, called from another translation unit.\n" % pr.get("gcc_flags", ""))
    w("| model | lagrangen rhs portable | lagrangen rhs x86-64-v3 | SymPy C rhs | CasADi C rhs | SymPy C rhs portable | CasADi C rhs portable | lambdify |")
    w("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in pipe:
        b = build.get(name)
        sc = peer(res, name, "sympy-c", "sympy_c_ns")
        cc = peer(res, name, "casadi-c", "casadi_c_ns")
        la = peer(res, name, "lambdify", "lambdify_call")
        if sc is None and cc is None:
            continue
        v3 = b.get("v3", {}).get("rhs_ns") if b else None
        scp, ccp = peer(res, name, "sympy-c", "sympy_c_portable_ns"), peer(res, name, "casadi-c", "casadi_c_portable_ns")
        w(f"| {name} | {fmt_s(b['rhs_ns']) if b else '-'} | {fmt_s(v3) if v3 else '-'} | {fmt_s(sc)} | {fmt_s(cc)} | {fmt_s(scp)} | {fmt_s(ccp)} | {fmt_s(la)} |")
    w("")

    jac = json.load(open(a.jacobians)) if a.jacobians else None
    jac_slow, jac_models = [], []
    if jac:
        w("### rhs_and_jacobians and mass_matrix beside the C peers, ns per call\n")
        w("`bench/peers/jacobians.py`: the peers' `rhs_jac` (ẋ, ∂ẋ/∂x, ∂ẋ/∂u, dense) and `mass` (M(q), dense), SymPy C (one `cse` over M, F and their derivatives; Cholesky solves in C) and CasADi C (`jacobian` of its `rhs`, `densify`), gcc %s, started %s. Checked before timing: A and B against central differences of the same tool's C rhs (≤ 1e-5), SymPy C against CasADi C (≤ 1e-9), M · B[NQ:, 0] = e₀ (≤ 1e-9). lagrangen: as in the rhs table. Phases minutes apart: the interleaved rounds below decide.\n"
          % (jac["gcc_flags"], jac["started"]))
        jr = {(r["model"], r["tool"], r["function"], r.get("isa", "x86-64-v3")): r for r in jac["results"]}
        for isa in ("x86-64-v3", "portable"):
            if not any(k[3] == isa for k in jr):
                continue
            w(f"| model ({isa}) | lagrangen rhs_and_jacobians | SymPy C rhs_jac | CasADi C rhs_jac | lagrangen mass_matrix | SymPy C mass | CasADi C mass |")
            w("|---|---:|---:|---:|---:|---:|---:|")
            for name in dict.fromkeys(r["model"] for r in jac["results"]):
                b = build.get(name)
                cells = [name]
                for ours, fn in (("rhs_and_jacobians_ns", "rhs_jac"), ("mass_matrix_ns", "mass")):
                    mine = (b.get("v3", {}).get(ours) if isa == "x86-64-v3" else b.get(ours)) if b else None
                    cells.append(fmt_s(mine))
                    for tool in ("sympy-c", "casadi-c"):
                        r = jr.get((name, tool, fn, isa))
                        cells.append(fmt_s(r["ns"]) if r and "ns" in r else ("skipped: " + r["skipped"][:90] if r else "-"))
                        if r and "ns" in r and mine:
                            jac_models.append(name)
                            if mine["median"] >= r["ns"]["median"]:
                                jac_slow.append(f"{name} {ours.removesuffix('_ns')} {isa} vs {tool} ({mine['median']:.1f} vs {r['ns']['median']:.1f} ns)")
                w("| " + " | ".join(cells) + " |")
            w("")
        bad = [c for c in jac["checks"] if not c["ok"]]
        w(f"Checks: {len(jac['checks'])} ({len(bad)} failed); worst A, B against central differences {max((c['max_rel_err'] for c in jac['checks'] if 'central' in c['check']), default=float('nan')):.1e}, SymPy C against CasADi C {max((c['max_rel_err'] for c in jac['checks'] if 'against CasADi' in c['check']), default=float('nan')):.1e}, M · B[NQ:, 0] = e₀ {max((c['max_rel_err'] for c in jac['checks'] if 'e0' in c['check']), default=float('nan')):.1e}.\n")

    pin = json.load(open(a.pinocchio)) if a.pinocchio else None
    pin_rows = []
    if pin:
        pin_build = build
        if a.pinocchio_lagrangen:
            pin_build = {b["model"]: b for b in json.load(open(a.pinocchio_lagrangen)).get("build", [])}
        w("### Generated code beside Pinocchio, ns per call\n")
        w("Pinocchio %s (C++, g++ `-O3`, `-march=x86-64-v3` and portable), the same planar chain, checked against the closed form of a chain of uniform rods at random states, masses and lengths (column `check`: max relative error of q̈ and M). lagrangen: the generated Rust, release, with `-C target-cpu=x86-64-v3` and portable (no `target-cpu`). Peers: `aba` for `rhs`, `crba` for `mass_matrix`, `computeABADerivatives` for `rhs_and_jacobians`. Ratio: Pinocchio / lagrangen at the same instruction set, medians, v3 / portable; above 1, lagrangen is faster.\n" % pin["versions"]["pin"])
        w("| model | check | lagrangen rhs v3 / portable | aba v3 / portable | ratio | lagrangen rhs_and_jacobians v3 / portable | computeABADerivatives v3 / portable | ratio | lagrangen mass_matrix v3 / portable | crba v3 / portable | ratio |")
        w("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for r in pin["results"]:
            b = pin_build.get(r["model"])
            c = r["check"]
            cells = [r["model"], f"{c['max_rel_err_qdd']:.0e} / {c['max_rel_err_mass']:.0e}" + ("" if c["agree"] else " DISAGREE")]
            for ours, theirs in (("rhs_ns", "aba"), ("rhs_and_jacobians_ns", "computeABADerivatives"), ("mass_matrix_ns", "crba")):
                v3, po = r["x86-64-v3"][theirs], r["portable"][theirs]
                mine = b.get(ours) if b else None
                mine_v3 = b.get("v3", {}).get(ours) if b else None
                cells.append(f"{mine_v3['median']:.4g} / {mine['median']:.4g}" if mine and mine_v3 else fmt_s(mine))
                cells.append(f"{v3['median']:.4g} / {po['median']:.4g}")
                ratio = po["median"] / mine["median"] if mine else None
                ratio_v3 = v3["median"] / mine_v3["median"] if mine_v3 else None
                cells.append(" / ".join(f"{x:.2f}" for x in (ratio_v3, ratio) if x) or "-")
                for x in (ratio, ratio_v3):
                    if x:
                        pin_rows.append((r["model"], ours, x))
            w("| " + " | ".join(cells) + " |")
        w("")

    # Targets.
    targets = []

    def target(text, ok, detail):
        targets.append((text, ok, detail))

    sc = pipe.get("slider_crank")
    sl = peer(res, "slider_crank", "sympy-lagrange", "file_to_code")
    if sc and median(sl):
        r = median(sl) / sc["total"]["median"]
        target("slider_crank file → code ≥ 100× faster than SymPy LagrangesMethod + rhs/Jacobian + cse + C", r >= 100, f"{r:.0f}× ({sc['total']['median'] * 1e3:.2f} ms vs {median(sl):.3f} s)")
    se = peer(res, "slider_crank", "symengine", "symengine_derive")
    if sc and median(se) and sc.get("equations"):
        e = sc["equations"]["median"]
        target("slider_crank derivation no slower than SymEngine's hand-written one", e <= median(se), f"equations {e * 1e3:.2f} ms (all symbolic work {1e3 * (sc['derive']['median'] + sc['simplify']['median']):.2f} ms) vs SymEngine {median(se) * 1e3:.2f} ms")
    p8 = pipe.get("pendulum_8")
    k8 = peer(res, "pendulum_8", "sympy-kane", "file_to_code")
    if p8 and median(k8):
        r = median(k8) / p8["total"]["median"]
        target("pendulum_8 file → code ≥ 10× faster than SymPy KanesMethod + cse + C", r >= 10, f"{r:.0f}× ({p8['total']['median'] * 1e3:.1f} ms vs {median(k8):.2f} s)")
    p20 = pipe.get("pendulum_20")
    if p20:
        t = p20["total"]["median"]
        target("pendulum_20 file → code under 1 s", t < 1.0, f"{t:.3f} s median (max {p20['total']['max']:.3f} s)")
    if a.hand:
        text = open(a.hand).read()
        m = re.search(r"ratio generated/hand-written slider_crank rhs \(median of (\d+) per-sample ratios, by turns\): ([0-9.]+) \(min ([0-9.]+), max ([0-9.]+)\)", text)
        if m:
            r = float(m.group(2))
            target("generated slider_crank rhs ≤ 1.1× the hand-written Rust one (both out of line, sampled by turns)", r <= 1.1,
                   f"ratio {r:.3f}, {m.group(1)} samples {m.group(3)}–{m.group(4)} (cargo bench -p lagrangen-generated)")
    b = build.get("slider_crank")
    cc = peer(res, "slider_crank", "casadi-c", "casadi_c_ns")
    if b and median(cc):
        g = b["rhs_ns"]["median"]
        target("generated slider_crank rhs faster than CasADi's C (gcc -O3)", g < median(cc), f"{g:.1f} ns vs {median(cc):.1f} ns")
    b20 = build.get("pendulum_20")
    if b20:
        t = b20["release_build_s"]["max"]
        target("generated code for N = 20 builds in release in under 60 s", t < 60, f"{t:.1f} s (debug {b20['debug_build_s']['max']:.1f} s)")
    # Issue 15's targets.
    ca_ratios, kane_ratios = [], []
    for name, p in pipe.items():
        if not name.startswith("pendulum_") and name != "slider_crank":
            continue
        ca = median(peer(res, name, "casadi", "file_to_code"))
        kn = median(peer(res, name, "sympy-kane", "file_to_code"))
        if ca:
            ca_ratios.append((name, ca / p["total"]["median"]))
        if kn:
            kane_ratios.append((name, kn / p["total"]["median"]))
    if ca_ratios:
        worst = min(ca_ratios, key=lambda x: x[1])
        target("file → code ≥ 1.5× faster than CasADi at every N from 1 to 20 (and the slider crank)", worst[1] >= 1.5,
               ", ".join(f"{n} {r:.2f}×" for n, r in ca_ratios))
    if kane_ratios:
        worst = min(kane_ratios, key=lambda x: x[1])
        target("file → code ≥ 50× faster than SymPy KanesMethod at every N", worst[1] >= 50, ", ".join(f"{n} {r:.0f}×" for n, r in kane_ratios))
    if sc and median(se) and sc.get("equations"):
        e = sc["equations"]["median"]
        target("slider_crank derivation (`equations`) at most 0.5× the hand-written SymEngine one (phases minutes apart)", e <= 0.5 * median(se), f"{e / median(se):.2f}× ({e * 1e3:.2f} ms vs {median(se) * 1e3:.2f} ms)")
    c_slow = []
    for name in pipe:
        b = build.get(name)
        mine = (b.get("v3", {}).get("rhs_ns") or b.get("rhs_ns")) if b else None
        for tool, stage in (("sympy-c", "sympy_c_ns"), ("casadi-c", "casadi_c_ns")):
            theirs = median(peer(res, name, tool, stage))
            if mine and theirs and mine["median"] >= theirs:
                c_slow.append(f"{name} vs {tool} ({mine['median']:.1f} vs {theirs:.1f} ns)")
    if build:
        target("generated rhs (x86-64-v3) faster than SymPy C and CasADi C (gcc -O3 -march=x86-64-v3) at every N (phases minutes apart)", not c_slow, "all faster" if not c_slow else "slower: " + ", ".join(c_slow))
    p_slow, p_models = [], []
    for name in pipe:
        b = build.get(name)
        for tool, stage in (("sympy-c", "sympy_c_portable_ns"), ("casadi-c", "casadi_c_portable_ns")):
            theirs = median(peer(res, name, tool, stage))
            if b and theirs:
                p_models.append(name)
                if b["rhs_ns"]["median"] >= theirs:
                    p_slow.append(f"{name} vs {tool} ({b['rhs_ns']['median']:.1f} vs {theirs:.1f} ns)")
    if p_models:
        target("generated rhs (portable) faster than SymPy C and CasADi C (gcc -O3, portable) at every N (phases minutes apart)", not p_slow, "all faster" if not p_slow else "slower: " + ", ".join(p_slow))
    if jac_models:
        target("generated rhs_and_jacobians and mass_matrix faster than SymPy C and CasADi C at every N they reach, x86-64-v3 and portable (phases minutes apart): " + ", ".join(dict.fromkeys(jac_models)),
               not jac_slow, "all faster" if not jac_slow else "slower: " + ", ".join(jac_slow))
    big = {p["model"]: p for p in json.load(open(a.pinocchio_lagrangen))["pipeline"]} if a.pinocchio_lagrangen else pipe
    big_build = {b["model"]: b for b in json.load(open(a.pinocchio_lagrangen)).get("build", [])} if a.pinocchio_lagrangen else build
    p50, b50 = big.get("pendulum_50"), big_build.get("pendulum_50")
    if p50:
        t = p50["total"]["median"]
        target("pendulum_50 file → code under 3 s", t < 3.0, f"{t:.2f} s median")
    if b50:
        t = b50["release_build_s"]["max"]
        target("pendulum_50 generated module builds in release in under 60 s", t < 60, f"{t:.1f} s (debug {b50['debug_build_s']['max']:.1f} s)")
    if pin_rows:
        slow = [f"{m} {f.removesuffix('_ns')} ({r:.2f})" for m, f, r in pin_rows if r <= 1.0]
        target("generated rhs, rhs_and_jacobians and mass_matrix faster than Pinocchio's aba, computeABADerivatives and crba at every N measured",
               not slow, "all faster" if not slow else "slower: " + ", ".join(slow))
    if a.paired:
        pa = json.load(open(a.paired))
        w("### Interleaved rounds (`bench/peers/paired.py`)\n")
        w("Each of %d rounds times lagrangen and its peer back to back, in alternating order, so that a slow minute of the machine costs both; a round's ratio is ours / theirs (below 1, lagrangen is faster). Values: min / median / max over the rounds. `equations`: lagrangen's phase (median of 3 in-process runs per round) against the hand-written SymEngine derivation (median of 3 fresh processes per round), ms; file → code: the same runs' total against CasADi's derive + codegen (median of 3 fresh processes per round). `rhs`, `rhs_and_jacobians`, `mass_matrix`: ns per call, the generated Rust (release, portable and `-C target-cpu=x86-64-v3`; one harness run per round) against the C drivers of peers.py and jacobians.py (gcc %s), medians of 3 runs per round. Started %s.\n" % (pa["rounds"], pr.get("gcc_flags", ""), pa["started"]))
        w("| comparison | lagrangen | peer | per-round ratio |")
        w("|---|---:|---:|---:|")
        fr = lambda r: f"{r['min']:.3g} / {r['median']:.3g} / {r['max']:.3g}"
        eq = pa["equations"].get("slider_crank")
        if eq:
            w(f"| slider_crank `equations`, ms | {fmt_s(eq['s']['lagrangen'], 1e3)} | SymEngine {fmt_s(eq['s']['symengine'], 1e3)} | {fr(eq['ratio']['lagrangen/symengine'])} |")
        ftc = pa.get("file_to_code", {}).get("slider_crank")
        if ftc:
            w(f"| slider_crank file → code, ms | {fmt_s(ftc['s']['lagrangen'], 1e3)} | CasADi {fmt_s(ftc['s']['casadi'], 1e3)} | {fr(ftc['ratio']['lagrangen/casadi'])} |")
        slow = {}
        for fn in ("rhs", "rhs_and_jacobians", "mass_matrix"):
            for model, r in pa.get(fn, {}).items():
                if "skipped" in r:
                    w(f"| {model} `{fn}` | skipped | | {r['skipped'][:120]} |")
                    continue
                for ours, tail in (("x86-64-v3", ""), ("portable", "_portable")):
                    for theirs, label in (("sympy-c", "SymPy C"), ("casadi-c", "CasADi C")):
                        q = r["ratio"].get(f"{ours}/{theirs}{tail}")
                        if q is None:
                            continue
                        w(f"| {model} `{fn}` {ours}, ns | {fmt_s(r['ns'][ours])} | {label}{' portable' if tail else ''} {fmt_s(r['ns'][theirs + tail])} | {fr(q)} |")
                        if q["median"] >= 1:
                            slow.setdefault(fn, []).append(f"{model} {ours} vs {label} ({q['median']:.2f})")
        w("")
        if eq:
            q = eq["ratio"]["lagrangen/symengine"]
            target("slider_crank derivation (`equations`) at most 0.5× the hand-written SymEngine one, interleaved rounds (median per-round ratio)",
                   q["median"] <= 0.5, f"{q['median']:.2f}× (rounds {q['min']:.2f}–{q['max']:.2f}×; {eq['s']['lagrangen']['median'] * 1e3:.3f} ms vs {eq['s']['symengine']['median'] * 1e3:.3f} ms)")
        if ftc:
            q = ftc["ratio"]["lagrangen/casadi"]
            target("slider_crank file → code ≥ 1.5× faster than CasADi, interleaved rounds (median per-round ratio)",
                   1 / q["median"] >= 1.5, f"{1 / q['median']:.2f}× (rounds {1 / q['max']:.2f}–{1 / q['min']:.2f}×; {ftc['s']['lagrangen']['median'] * 1e3:.2f} ms vs {ftc['s']['casadi']['median'] * 1e3:.2f} ms)")
        for fn in ("rhs", "rhs_and_jacobians", "mass_matrix"):
            got = {m: r for m, r in pa.get(fn, {}).items() if "skipped" not in r}
            if not got:
                continue
            sl = slow.get(fn, [])
            keys = ("x86-64-v3/sympy-c", "x86-64-v3/casadi-c", "portable/sympy-c_portable", "portable/casadi-c_portable")
            target(f"generated {fn} faster than SymPy C and CasADi C at the same instruction set, interleaved rounds (median per-round ratio), " + ", ".join(got),
                   not sl, ("all faster (v3 / SymPy C, v3 / CasADi C; portable / SymPy C, portable / CasADi C): " + ", ".join(m + " " + " / ".join(f"{r['ratio'][k]['median']:.2f}" for k in keys if k in r["ratio"]) for m, r in got.items())) if not sl else "slower: " + ", ".join(sl))
    w("### Targets\n")
    w("| target | result | measured |")
    w("|---|---|---|")
    for text, ok, detail in targets:
        w(f"| {text} | {'PASS' if ok else 'FAIL'} | {detail} |")
    w("")
    table = "\n".join(out)
    print(table)
    if a.results:
        head = [
            "# Benchmark results",
            "",
            f"Written by `bench/peers/run` on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, "
            f"{platform.machine()}, {pr['machine'].get('nproc', '?')} cores ({pr['machine'].get('cpu', '?')}), "
            f"load average {pr['machine'].get('loadavg_start', '?')} at the start of the peers. "
            f"Python {pr['versions'].get('python')}, SymPy {pr['versions'].get('sympy')}, SymEngine {pr['versions'].get('symengine')}, "
            f"CasADi {pr['versions'].get('casadi')}, gcc {pr['versions'].get('gcc')}. The machine is shared: compare ratios within this file.",
            "",
        ]
        body = table
        if a.lagrangen_md:
            body += "\n## lagrangen on its own (`lagrangen bench`)\n\n" + open(a.lagrangen_md).read()
        if a.hand:
            body += "\n## Generated code against hand-written Rust (`cargo bench -p lagrangen-generated`)\n\n```text\n" + open(a.hand).read().strip() + "\n```\n"
        # Hand-written analysis below "## Notes" is kept across runs.
        notes = ""
        try:
            old = open(a.results).read()
            i = old.find("\n## Notes")
            if i >= 0:
                notes = old[i:]
        except OSError:
            pass
        open(a.results, "w").write("\n".join(head) + body + notes)
        print(f"wrote {a.results}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
