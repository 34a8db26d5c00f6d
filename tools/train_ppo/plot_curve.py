#!/usr/bin/env python3
"""Plots a train_ppo training curve (--csv): return, success and crash rates against env steps."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> int:
    if len(sys.argv) != 3:
        print("usage: plot_curve.py CURVE.csv OUT.png", file=sys.stderr)
        return 2
    with open(sys.argv[1], newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        print("plot_curve.py: no rows in " + sys.argv[1], file=sys.stderr)
        return 1
    steps = [float(r["env_steps"]) for r in rows]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    a.plot(steps, [float(r["mean_return"]) for r in rows])
    a.set_ylabel("mean episode return")
    a.grid(True, alpha=0.3)
    b.plot(steps, [float(r["success_rate"]) for r in rows], label="success (every gate)")
    b.plot(steps, [float(r["crash_rate"]) for r in rows], label="crash")
    b.set_ylabel("rate")
    b.set_xlabel("environment steps")
    b.set_ylim(-0.05, 1.05)
    b.legend()
    b.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=100)
    return 0


if __name__ == "__main__":
    sys.exit(main())
