#!/usr/bin/env python3
"""Held-out race tracks for evaluating a trained policy on tracks it never trained on.

The trainer draws its random tracks in C++ (tools/train_ppo/random_track.hpp) from its own seeded
stream; these come from Python's random module with another seed, so none of them is a training
track. Their geometry spans the curriculum's last stage (turns up to 1.5 rad per leg, gates facing up
to 0.7 rad off their leg, legs of 4-12 m, climbs up to a quarter of the leg, heights 1.5-6.5 m), like the shipped
tracks. Written in the shipped tracks' JSON format (data/tracks/), flown with
`race_sim --track data/tracks_heldout/heldout_K.json`.

    tools/train_ppo/heldout_tracks.py --seed 20261222 --count 5 --out data/tracks_heldout
    tools/train_ppo/heldout_tracks.py --seed 20261224 --count 5 --out data/tracks_validation --name validation

The validation tracks (same geometry, another seed) choose among a run's checkpoints; the held-out
ones are flown once, by the policy chosen, and reported.
"""
import argparse
import json
import math
import os
import random


def track(rng, index, prefix="heldout", purpose="Held-out evaluation track"):
    gates = rng.randint(5, 7)
    heading = 0.0
    x, y, h = 0.0, 0.0, 1.5
    out = []
    for i in range(gates):
        if i > 0:
            heading += rng.uniform(-1.5, 1.5)
        d = rng.uniform(8.0, 12.0) if i == 0 else rng.uniform(4.0, 12.0)
        climb = min(3.0, 0.25 * d) * (0.3 if i == 0 else 1.0)  # at most a quarter of the leg, as in height_turns
        h = min(6.5, max(1.5, h + rng.uniform(-climb, climb)))
        x += d * math.cos(heading)
        y += d * math.sin(heading)
        yaw = heading + rng.uniform(-0.7, 0.7)
        out.append({"id": i, "position_ned_m": [round(x, 2), round(y, 2), round(-h, 2)],
                    "yaw_deg": round(math.degrees(math.atan2(math.sin(yaw), math.cos(yaw))), 1)})
    return {
        "name": f"{prefix}_{index}",
        "description": f"{purpose} (tools/train_ppo/heldout_tracks.py): never flown in training.",
        "laps": 1,
        "start": {"position_ned_m": [0.0, 0.0, -1.5], "yaw_deg": 0.0},
        "gates": out,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=20261222)
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--out", default="data/tracks_heldout")
    ap.add_argument("--name", default="heldout", help="file and track name prefix (validation: choosing a checkpoint)")
    a = ap.parse_args()
    purpose = "Held-out evaluation track" if a.name == "heldout" else "Validation track, for choosing among checkpoints"
    rng = random.Random(a.seed)
    os.makedirs(a.out, exist_ok=True)
    for k in range(1, a.count + 1):
        path = os.path.join(a.out, f"{a.name}_{k}.json")
        with open(path, "w") as f:
            json.dump(track(rng, k, a.name, purpose), f, indent=2)
            f.write("\n")
        print(path)


if __name__ == "__main__":
    main()
