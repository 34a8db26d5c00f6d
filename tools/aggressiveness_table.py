#!/usr/bin/env python3
"""Speed/risk table of the trajectory pilot: lap time and success against the planner's aggressiveness.

One knob scales the two limits the plan is built to, from the shipped data/config/trajectory_pilot.json:
the share of the vehicle's thrust the plan may use (plan.thrust_fraction, shipped 0.7) and the speed
cap (plan.speed_max_mps, shipped 12 m/s). Aggressiveness 1.0 is the shipped config; 0.8 plans to 80 % of
both, 1.2 to 120 % (thrust_fraction capped at 1.0). Every level flies every shipped track on N seeds
with race_sim's defaults otherwise: vision pipeline, vq1 look, map prior, VQ1 telemetry (exact attitude,
position and velocity), no latency; on each vehicle preset given. Cells: successes, median lap (s).

  tools/aggressiveness_table.py --race-sim build/default/tools/race_sim [--seeds 10]
      [--levels 0.6,0.8,1.0,1.2,1.4] [--vehicles racer_5inch,racer_5inch_twr8] [--tracks circuit,...]
"""
import argparse
import copy
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SUMMARY = re.compile(r"success (\d+)/(\d+), median lap ([0-9.]+|-+|n/a)")


def scaled(base, level):
    cfg = copy.deepcopy(base)
    plan = cfg["plan"]
    plan["thrust_fraction"] = round(min(1.0, plan["thrust_fraction"] * level), 4)
    plan["speed_max_mps"] = round(plan["speed_max_mps"] * level, 3)
    return cfg


def fly(race_sim, config, track, vehicle, seed, seeds):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(config, f)
        path = f.name
    try:
        out = subprocess.run([race_sim, "--track", track, "--controller", "trajectory", "--vehicle", vehicle,
                              "--seed", str(seed), "--seeds", str(seeds), "--no-log", "--quiet",
                              "--trajectory-config", path],
                             capture_output=True, text=True, check=False, cwd=ROOT)
    finally:
        os.unlink(path)
    text = out.stdout + out.stderr
    m = SUMMARY.search(text)
    if m is None:
        sys.exit(f"race_sim gave no summary for {track} / {vehicle}:\n{text}")
    return int(m.group(1)), int(m.group(2)), m.group(3)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--race-sim", default=os.path.join(ROOT, "build", "default", "tools", "race_sim"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--levels", default="0.6,0.8,1.0,1.2,1.4")
    ap.add_argument("--vehicles", default="racer_5inch,racer_5inch_twr8")
    ap.add_argument("--tracks", default="circuit,height_turns,split_s")
    a = ap.parse_args()
    with open(os.path.join(ROOT, "data", "config", "trajectory_pilot.json")) as f:
        base = json.load(f)
    tracks = a.tracks.split(",")
    print(f"race_sim --controller trajectory --trajectory-config <level> --seeds {a.seeds} (seeds {a.seed}.."
          f"{a.seed + a.seeds - 1}): vision pipeline, vq1 look, map prior, VQ1 telemetry, no latency. Cells: "
          "successes, median lap (s).\n")
    print("| vehicle | aggressiveness | thrust_fraction | speed_max_mps | " + " | ".join(tracks) + " |")
    print("|---|---|---|---|" + "---|" * len(tracks))
    for vehicle in a.vehicles.split(","):
        for level in (float(x) for x in a.levels.split(",")):
            cfg = scaled(base, level)
            cells = []
            for t in tracks:
                ok, n, lap = fly(a.race_sim, cfg, t, vehicle, a.seed, a.seeds)
                cells.append(f"{ok}/{n}, {lap} s")
            plan = cfg["plan"]
            print(f"| {vehicle} | {level:.1f} | {plan['thrust_fraction']} | {plan['speed_max_mps']} | " +
                  " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
