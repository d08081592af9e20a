#!/usr/bin/env python3
"""Rewrites results.json and csv_sample.json from a run of the paper job.

    python3 tests/reference/paper/regenerate.py [--lagrangen target/release/lagrangen] [--check]

Runs `lagrangen paper --out <temporary folder>` and updates, next to this
file, the two references that tests/paper.rs
(`the_output_equals_the_output_from_before_the_split`) compares the job
with: results.json (the job's results without wall times) and
csv_sample.json (for each CSV file its header, its row count and every
100th row and the last, as printed). Only the values change: every number
and string of the references takes the run's value at the same place (lists
of objects matched by `name` or `key`, as the test matches them), and the
sampled CSV rows the run's rows, so the references pin what they pinned
before and nothing the job has gained since. A reference key the run no
longer has is an error. With --check it writes nothing and prints the
largest relative changes the update would make (the test allows 1e-12).

Regenerate only when a change of the numbers is intended, and say in the
commit and in README.md why they changed. Standard library only.
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent.parent
WALL = {"timings_s", "wall_s"}


def updated(want, got, path):
    """`want` with each value replaced by `got`'s at the same place."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            sys.exit(f"{path}: an object in the reference, {type(got).__name__} in the run")
        missing = [k for k in want if k not in got and k not in WALL]
        if missing:
            sys.exit(f"{path}: the run has no {', '.join(missing)}")
        return {k: updated(w, got[k], f"{path}.{k}") for k, w in want.items() if k not in WALL}
    if isinstance(want, list):
        if not isinstance(got, list):
            sys.exit(f"{path}: a list in the reference, {type(got).__name__} in the run")
        key = next((k for k in ("name", "key") if want and all(isinstance(w, dict) and k in w for w in want)), None)
        if key:
            by = {g.get(key): g for g in got if isinstance(g, dict)}
            if any(w[key] not in by for w in want):
                sys.exit(f"{path}: the run lacks a row of {[w[key] for w in want if w[key] not in by]}")
            return [updated(w, by[w[key]], f"{path}[{w[key]}]") for w in want]
        if len(want) != len(got):
            sys.exit(f"{path}: {len(want)} entries in the reference, {len(got)} in the run")
        return [updated(w, g, f"{path}[{i}]") for i, (w, g) in enumerate(zip(want, got))]
    return got


def csv_updated(want, path):
    """The sampled rows of `want` from the run's CSV file, its columns matched by name (as the test matches them)."""
    lines = path.read_text().splitlines()
    cols, now = want["header"].split(","), lines[0].split(",")
    if any(c not in now for c in cols) or len(lines) - 1 != want["rows"]:
        sys.exit(f"{path.name}: a column or the row count changed; the test would fail on it, not on numbers")
    at = [now.index(c) for c in cols]
    return dict(want, sample={i: ",".join(lines[int(i) + 1].split(",")[c] for c in at) for i in want["sample"]})


def changes(want, got, path, out):
    """(relative change, path) of every number of `want` that `got` changes."""
    if isinstance(want, dict) and isinstance(got, dict):
        for k, w in want.items():
            if k in got:
                changes(w, got[k], f"{path}.{k}", out)
    elif isinstance(want, list) and isinstance(got, list):
        for i, (w, g) in enumerate(zip(want, got)):
            changes(w, g, f"{path}[{i}]", out)
    elif isinstance(want, (int, float)) and isinstance(got, (int, float)) and not isinstance(want, bool):
        if want != got:
            out.append((abs(want - got) / max(abs(want), abs(got), 1e-300), path))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lagrangen", default=str(ROOT / "target" / "release" / "lagrangen"))
    ap.add_argument("--check", action="store_true", help="print the changes, write nothing")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="lagrangen-paper-ref-") as tmp:
        out = Path(tmp) / "paper"
        p = subprocess.run([a.lagrangen, "paper", "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            sys.exit(f"lagrangen paper failed:\n{p.stderr[-3000:]}")
        results = updated(json.loads((HERE / "results.json").read_text()), json.loads((out / "results.json").read_text()), "results")
        old_samples = json.loads((HERE / "csv_sample.json").read_text())
        names = sorted(old_samples)
        samples = {n: csv_updated(old_samples[n], out / n) for n in names}
    if a.check:
        found = []
        changes(json.loads((HERE / "results.json").read_text()), results, "results", found)
        old = json.loads((HERE / "csv_sample.json").read_text())
        for n in names:
            for i, row in old[n]["sample"].items():
                new = samples[n]["sample"].get(i)
                if new is None:
                    continue
                for c, (w, g) in enumerate(zip(row.split(","), new.split(","))):
                    if w != g:
                        try:
                            wf, gf = float(w), float(g)
                        except ValueError:
                            found.append((float("inf"), f"{n} row {i} column {c}"))
                            continue
                        found.append((abs(wf - gf) / max(abs(wf), abs(gf), 1e-300), f"{n} row {int(i) + 2} column {c}"))
        found.sort(reverse=True)
        print(f"{len(found)} numbers change; the largest relative changes:")
        for r, where in found[:25]:
            print(f"  {r:.2e}  {where}")
        return
    (HERE / "results.json").write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    (HERE / "csv_sample.json").write_text(json.dumps(samples, indent=0, sort_keys=True) + "\n")
    print(f"wrote {HERE / 'results.json'} and {HERE / 'csv_sample.json'}")


if __name__ == "__main__":
    main()
