#!/usr/bin/env python3
"""One chunk's output as one JSON line: episodes, mean, sample standard
deviation and mean steps per episode, from the reference's `-v 3` log or our
`--json` report."""
import json
import math
import re
import sys

name, side, planner, problem, seconds, seed, out, err = sys.argv[1:9]
text = open(out, encoding="utf-8", errors="replace").read()
if side == "ref":
    text += open(err, encoding="utf-8", errors="replace").read()
    returns = [float(x) for x in re.findall(r"Total discounted reward = (\S+)", text)]
    steps = [int(x) for x in re.findall(r"Simulation terminated in (\d+) steps", text)]
    n = len(returns)
    if n == 0 or len(steps) != n:
        sys.exit(f"{name}: {n} returns, {len(steps)} step counts")
    mean = sum(returns) / n
    sd = math.sqrt(sum((r - mean) ** 2 for r in returns) / (n - 1)) if n > 1 else 0.0
    record = dict(n=n, mean=mean, sd=sd, steps=sum(steps) / n, returns=returns)
else:
    report = json.loads(text)
    n = report["episodes"]
    record = dict(n=n, mean=report["mean"], sd=report["std_dev"],
                  steps=report["decisions"] / n,
                  simulations_per_decision=report.get("simulations_per_decision"))
record = dict(name=name, side=side, planner=planner, problem=problem,
              seconds=float(seconds), seed=int(seed), **record)
print(json.dumps(record, separators=(",", ":")))
