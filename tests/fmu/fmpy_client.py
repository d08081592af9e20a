"""FMPy, a real FMI importer, loads lagrangen's FMUs: tests/fmu.rs runs this.

    python fmpy_client.py CASES.json RESULTS.json

CASES.json is a list of cases: {"name", "fmu", "interface" ("ModelExchange"
or "CoSimulation"), "t_end", "samples", "start_values" {name: value},
"square" (null or {"input", "amplitude", "omega"}: amplitude*square(omega*t),
+1 on [2k*pi, (2k+1)*pi)), "reference" (lagrangen simulate's trajectory.csv
on the same grid), "states" [names]}. For each case it validates the model
description, simulates with FMPy on the grid, and writes what it measured:
the validation problems, the largest difference from the reference relative
to the reference's largest magnitude per state, and the relative drift of
the FMU's energy output. The test decides what passes.
"""

import csv
import json
import math
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu


def square_signal(spec, t_end):
    """The input as FMPy's structured array: each switching time twice, so
    that FMPy treats it as a step (an event for Model Exchange)."""
    a, w = spec["amplitude"], spec["omega"]
    switches = []
    k = 1
    while k * math.pi / w < t_end:
        switches.append(k * math.pi / w)
        k += 1
    rows = [(0.0, a)]
    for k, ts in enumerate(switches, start=1):
        before = a if k % 2 == 1 else -a
        rows.append((ts, before))
        rows.append((ts, -before))
    last = a if len(switches) % 2 == 0 else -a
    rows.append((t_end, last))
    return np.array(rows, dtype=[("time", np.float64), (spec["input"], np.float64)])


def read_reference(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.split(" [")[0] for h in rows[0]]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return header, data


def run(case):
    out = {"name": case["name"]}
    problems = validate_fmu(case["fmu"])
    out["validation_problems"] = [str(p) for p in problems]
    md = read_model_description(case["fmu"])
    out["fmi_version"] = md.fmiVersion
    header, ref = read_reference(case["reference"])
    t = ref[:, 0]
    dt = t[1] - t[0]
    kw = dict(
        fmi_type=case["interface"],
        stop_time=case["t_end"],
        output_interval=dt,
        start_values=case["start_values"],
        output=case["states"] + ["lagrangen.energy"],
        relative_tolerance=case.get("rtol", 1e-10),
    )
    if case["interface"] == "ModelExchange":
        kw["solver"] = "CVode"
    if case.get("square"):
        kw["input"] = square_signal(case["square"], case["t_end"])
    res = simulate_fmu(case["fmu"], **kw)
    out["samples"] = len(res)
    # FMPy adds rows at input events (a time twice: before and after the
    # step); on the reference's grid, take the last row at each time.
    idx = np.searchsorted(res["time"], t + 1e-9, side="right") - 1
    idx = np.clip(idx, 0, len(res) - 1)
    out["grid_mismatch"] = float(np.max(np.abs(res["time"][idx] - t)))
    errs = {}
    for s in case["states"]:
        r = ref[:, header.index(s)]
        errs[s] = float(np.max(np.abs(res[s][idx] - r)) / max(np.max(np.abs(r)), 1e-300))
    out["relative_error"] = errs
    e = res["lagrangen.energy"]
    out["energy_drift"] = float(np.max(np.abs(e - e[0])) / max(abs(e[0]), 1e-300))
    return out


def main():
    cases = json.load(open(sys.argv[1]))
    results = [run(c) for c in cases]
    json.dump(results, open(sys.argv[2], "w"), indent=1)


if __name__ == "__main__":
    main()
