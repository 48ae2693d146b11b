#!/usr/bin/env python3
"""The tables of docs/benchmarks.md's section on the DESPOT reference, from
results.jsonl: chunks of one (side, planner, problem, seconds) pooled exactly
from their episode counts, means and sample standard deviations."""
import json
import math
import os
from collections import defaultdict

here = os.path.dirname(os.path.abspath(__file__))
groups = defaultdict(list)
with open(os.path.join(here, "results.jsonl"), encoding="utf-8") as f:
    for line in f:
        if line.strip():
            r = json.loads(line)
            groups[(r["side"], r["planner"], r["problem"], r["seconds"])].append(r)


def pooled(chunks):
    n = sum(c["n"] for c in chunks)
    mean = sum(c["n"] * c["mean"] for c in chunks) / n
    # Within-chunk plus between-chunk sums of squares: the sample variance
    # of all the episodes together.
    ss = sum((c["n"] - 1) * c["sd"] ** 2 + c["n"] * (c["mean"] - mean) ** 2 for c in chunks)
    se = math.sqrt(ss / (n - 1) / n) if n > 1 else float("nan")
    steps = [c for c in chunks if "steps" in c]
    mean_steps = sum(c["n"] * c["steps"] for c in steps) / sum(c["n"] for c in steps) if steps else None
    return n, mean, se, mean_steps


problems = [("rs78", "RockSample[7,8]"), ("rs1111", "RockSample[11,11]"), ("tag", "Tag")]
for seconds in (0.1, 1.0):
    print(f"### {seconds:g} s per step\n")
    print("| problem | reference DESPOT | our DESPOT | reference POMCP | our POMCP | our POMCP, `--knowledge` |")
    print("|---|---|---|---|---|---|")
    verdicts = []
    for key, label in problems:
        cells = []
        for planner in ("despot", "pomcp"):
            stats = {side: pooled(groups[(side, planner, key, seconds)])
                     if (side, planner, key, seconds) in groups else None for side in ("ref", "ours")}
            columns = [stats["ref"], stats["ours"]]
            mine = stats["ours"]
            if planner == "pomcp":
                # Our POMCP with the domain's preferred actions (RockSample),
                # as the reference's POMCP has its RockSample prior: where
                # it has been run, the row's verdict is on it.
                chunks = groups.get(("ours", "pomcp-knowledge", key, seconds))
                knowing = pooled(chunks) if chunks else None
                columns.append(knowing)
                mine = knowing or mine
            for i, s in enumerate(columns):
                if s is None:
                    cells.append("(no knowledge)" if key == "tag" and i == 2 else "not yet run")
                    continue
                n, mean, se, _ = s
                text = f"{mean:.3f} ± {se:.3f}"
                if n < 100:
                    text += f" ({n} episodes)"
                if i > 0 and stats["ref"] is not None and mean >= stats["ref"][1]:
                    text = f"**{text}**"
                cells.append(text)
            r, o = stats["ref"], mine
            if r and o:
                # At least the reference's within the 95 % intervals: our
                # upper end is not below the reference's lower end.
                ok = o[1] + 1.96 * o[2] >= r[1] - 1.96 * r[2]
                verdicts.append(f"{label} {planner}: ours {o[1]:.3f}, ref {r[1]:.3f}, "
                                f"{'met' if ok else 'NOT met'}; n {o[0]}/{r[0]}; "
                                f"steps {o[3] or 0:.1f}/{r[3] or 0:.1f}")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print()
    for v in verdicts:
        print("<!--", v, "-->")
    print()
