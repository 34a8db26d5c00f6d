#!/usr/bin/env python3
"""Robustness table: the race under one host degradation at a time (race_sim --sim-config).

Each row starts from a shipped host file (data/sim/vq2_qualifier.json or vq1_default.json), changes
one thing (IMU rate or noise, command latency, repeated, dropped or late frames, map error, a wrong told
calibration, vq1 telemetry noise), and flies every shipped track on N seeds with the vision pipeline,
the PID pilot and the map prior. It prints a Markdown table: successes per track, the median lap, and
the estimator's position error (the median over seeds of each race's p95; IMU-only hosts).

  tools/robustness_table.py --race-sim build/default/tools/race_sim [--seeds 10] [--tracks circuit,...]
"""
import argparse
import copy
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load(name):
    with open(os.path.join(ROOT, "data", "sim", name)) as f:
        return json.load(f)


def merged(base, change):
    out = copy.deepcopy(base)
    for key, value in change.items():
        if isinstance(value, dict):
            out[key] = merged(out.get(key, {}), value)
        else:
            out[key] = value
    return out


VQ2 = "vq2_qualifier.json"  # IMU only at 55 Hz, 5 % repeated frames
VQ1 = "vq1_default.json"  # exact attitude, position, velocity
# The conditions issue 14 sets, each alone, on both telemetry profiles: (label, change).
CONDITIONS = [
    ("as shipped", {}),
    ("map error 0.5 m, 5 deg per gate", {"map_error": {"position_std_m": 0.5, "yaw_std_deg": 5.0}}),
    ("command latency 40 ms", {"transport": {"command_latency_s": 0.04}}),
    ("IMU noise x3", {"imu": {"gyro_noise_std_radps": 0.03, "accel_noise_std_mps2": 0.24}}),
    ("camera tilt told 5 deg high", {"camera_told": {"up_tilt_deg": 25.0}}),
    ("camera tilt told 5 deg low", {"camera_told": {"up_tilt_deg": 15.0}}),
    ("focal length told 10 % long", {"camera_told": {"intrinsics": {"fx_px": 352.0, "fy_px": 352.0}}}),
    ("focal length told 10 % short", {"camera_told": {"intrinsics": {"fx_px": 288.0, "fy_px": 288.0}}}),
    ("10 % duplicated frames", {"transport": {"repeated_frame_probability": 0.1}}),
    ("10 % dropped frames", {"transport": {"dropped_frame_probability": 0.1}}),
]
LATE_FRAMES = {"transport": {"late_frame_probability": 0.3, "late_frame_max_delay_s": 0.06}}
# (label, base file, change): VQ2 host rows, then VQ1 host rows, then a few more.
ROWS = [("vq2: " + label, VQ2, change) for label, change in CONDITIONS] + \
       [("vq1: " + label, VQ1, change) for label, change in CONDITIONS] + [
    ("vq2: IMU 30 Hz", VQ2, {"imu": {"rate_hz": 30.0}}),
    ("vq2: IMU 500 Hz", VQ2, {"imu": {"rate_hz": 500.0}}),
    ("vq2: all of vq2_qualifier_degraded.json", "vq2_qualifier_degraded.json", {}),
    ("vq1: telemetry noise 0.1 m, 0.1 m/s, 0.01 rad", VQ1,
     {"telemetry": {"position_noise_std_m": 0.1, "velocity_noise_std_mps": 0.1, "attitude_noise_std_rad": 0.01}}),
    # Transport jitter: a late frame shows the scene (and carries the capture time) of up to 60 ms
    # before its step; the ESKF takes its fix at the capture time. Last, so the rows above keep
    # their numbers (--rows).
    ("vq2: 30 % of frames late by up to 60 ms", VQ2, LATE_FRAMES),
    ("vq1: 30 % of frames late by up to 60 ms", VQ1, LATE_FRAMES),
]

SUMMARY = re.compile(r"success (\d+)/(\d+), median lap ([0-9.]+|-+|n/a)")
POSITION = re.compile(r"position p50 [0-9.]+ / p95 ([0-9.]+)")


def fly(race_sim, config, track, seed, seeds):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(config, f)
        path = f.name
    try:
        out = subprocess.run([race_sim, "--track", track, "--seed", str(seed), "--seeds", str(seeds),
                              "--no-log", "--quiet", "--sim-config", path],
                             capture_output=True, text=True, check=False, cwd=ROOT)
    finally:
        os.unlink(path)
    text = out.stdout + out.stderr
    m = SUMMARY.search(text)
    if m is None:
        sys.exit(f"race_sim gave no summary for {track}:\n{text}")
    p95 = [float(x) for x in POSITION.findall(text)]
    lap = m.group(3)
    return int(m.group(1)), int(m.group(2)), lap, (statistics.median(p95) if p95 else None)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--race-sim", default=os.path.join(ROOT, "build", "default", "tools", "race_sim"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tracks", default="circuit,height_turns,split_s")
    ap.add_argument("--rows", default="", help="comma-separated row numbers (1-based); empty: all")
    a = ap.parse_args()
    tracks = a.tracks.split(",")
    rows = ROWS if not a.rows else [ROWS[int(i) - 1] for i in a.rows.split(",")]
    print(f"race_sim --sim-config <row> --seeds {a.seeds} (seeds {a.seed}..{a.seed + a.seeds - 1}), vision "
          "pipeline, vq1 look, PID pilot, map prior. Cells: successes, median lap (s), estimator position "
          "error p95 (m, median over seeds; IMU-only hosts).\n")
    print("| host | " + " | ".join(tracks) + " |")
    print("|---|" + "---|" * len(tracks))
    for label, base, change in rows:
        config = merged(load(base), change)
        cells = []
        for t in tracks:
            ok, n, lap, p95 = fly(a.race_sim, config, t, a.seed, a.seeds)
            cell = f"{ok}/{n}, {lap} s"
            if p95 is not None:
                cell += f", {p95:.2f} m"
            cells.append(cell)
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
