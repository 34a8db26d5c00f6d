#!/usr/bin/python3
"""plot_run.py: the plots a person wants from a racetick run directory.

    /usr/bin/python3 tools/plot_run.py <run_dir> --out <dir>

Writes <dir>/trajectory.png (top and side view, from the simulator's truth.p_ned or telemetry.p_ned,
with the track's gates when meta.json has them), states.png
(state timeline with gate passes and dropouts), latency.png (per-stage histograms against the
seed budgets) and commands.png (throttle, roll, pitch, yaw: guarded and raw). Uses Debian's
python3-matplotlib (Agg backend, no display needed). Budgets mirror racetick::stage_budgets_s.
"""
import argparse
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["detector", "keypoints", "pnp", "samd", "igpp", "state", "controller", "log", "total"]
BUDGET_MS = {"detector": 5.0, "keypoints": 3.0, "pnp": 0.5, "samd": 0.6, "igpp": 0.1, "state": 0.1,
             "controller": 0.5, "log": 0.2, "total": 10.0}
STATES = ["IDLE", "SEEK", "APPROACH", "TRANSIT", "RECOVER", "DONE"]
STATE_COLOURS = {"IDLE": "#bbbbbb", "SEEK": "#f0c040", "APPROACH": "#4090e0", "TRANSIT": "#40c060",
                 "RECOVER": "#e05050", "DONE": "#9060c0"}


def read_run(run_dir):
    ticks, dropouts = [], []
    with open(os.path.join(run_dir, "ticks.jsonl"), "rb") as f:
        data = f.read()
    lines = data.split(b"\n")
    if lines and lines[-1] != b"":
        lines = lines[:-1]  # torn last line (no newline): ignored, as the reader does
    for raw in lines:
        if not raw:
            continue
        try:
            j = json.loads(raw)
        except ValueError:
            continue
        if "dropout" in j:
            dropouts.append(j["dropout"])
        else:
            ticks.append(j)
    meta = {}
    try:
        with open(os.path.join(run_dir, "meta.json")) as f:
            meta = json.load(f)
    except (OSError, ValueError):
        pass
    return meta, ticks, dropouts


def num(v, default=float("nan")):
    return v if isinstance(v, (int, float)) else default


def position(t):
    """World NED position of a tick: the simulator's truth when logged (also without VQ1 telemetry),
    else telemetry.p_ned; None when neither is there."""
    truth = t.get("truth")
    if isinstance(truth, dict) and isinstance(truth.get("p_ned"), list):
        return truth["p_ned"]
    return t.get("telemetry", {}).get("p_ned")


def draw_gates(meta, top, side):
    """The track's gates from meta.json (extra.track.gates, written by racetick::sim): each inner
    opening (1.5 m, or the gate model's) as a bar across its through-direction, with its id."""
    gates = meta.get("extra", {}).get("track", {}).get("gates", [])
    half = 0.5 * num(meta.get("gate", {}).get("inner_size_m", 1.5), 1.5)
    for k, g in enumerate(gates):
        p, yaw = g.get("p_ned"), num(g.get("yaw_rad", 0.0), 0.0)
        if not isinstance(p, list) or len(p) != 3:
            continue
        # Gate x axis (right) in the world, horizontal: (-sin yaw, cos yaw) in (north, east).
        dn, de = -math.sin(yaw) * half, math.cos(yaw) * half
        label = "gate" if k == 0 else None
        top.plot([p[1] - de, p[1] + de], [p[0] - dn, p[0] + dn], color="#e07020", lw=3, zorder=3, label=label)
        top.annotate(str(g.get("id", k)), (p[1], p[0]), textcoords="offset points", xytext=(6, 6), fontsize=8,
                     color="#a04010")
        side.plot([p[0], p[0]], [-p[2] - half, -p[2] + half], color="#e07020", lw=3, zorder=3)
    return len(gates)


def plot_trajectory(meta, ticks, out):
    pts = [(position(t), t["state"]) for t in ticks if position(t) is not None]
    source = "simulator truth" if any(isinstance(t.get("truth"), dict) for t in ticks) else "telemetry.p_ned"
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5.5))
    n_gates = draw_gates(meta, top, side)
    if not pts:
        for ax in (top, side):
            ax.text(0.5, 0.5, "no truth.p_ned or telemetry.p_ned in this log", ha="center", va="center",
                    transform=ax.transAxes)
    else:
        n = [num(p[0][0]) for p in pts]
        e = [num(p[0][1]) for p in pts]
        up = [-num(p[0][2]) for p in pts]
        top.plot(e, n, color="#888888", lw=0.8, zorder=1)
        side.plot(n, up, color="#888888", lw=0.8, zorder=1)
        for s in STATES:
            idx = [i for i, p in enumerate(pts) if p[1] == s]
            if idx:
                top.scatter([e[i] for i in idx], [n[i] for i in idx], s=6, color=STATE_COLOURS[s], label=s, zorder=2)
                side.scatter([n[i] for i in idx], [up[i] for i in idx], s=6, color=STATE_COLOURS[s], zorder=2)
        passes = [t for t in ticks if t.get("gate_passed") and position(t) is not None]
        for t in passes:
            p = position(t)
            top.plot(num(p[1]), num(p[0]), "k^", ms=8, zorder=4)
            side.plot(num(p[0]), -num(p[2]), "k^", ms=8, zorder=4)
        top.plot(e[0], n[0], "ko", ms=6, mfc="none", zorder=4, label="start")
        top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", fontsize=8, markerscale=2)
    top.set_title("top view (world NED)")
    top.set_xlabel("east [m]")
    top.set_ylabel("north [m]")
    side.set_title("side view")
    side.set_xlabel("north [m]")
    side.set_ylabel("height (-down) [m]")
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
    fig.suptitle("trajectory from %s (^ = gate passed by the state machine%s)" %
                 (source, ", orange = the track's %d gates" % n_gates if n_gates else ""))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_states(ticks, dropouts, out):
    t = [num(x["t"]) for x in ticks]
    s = [STATES.index(x["state"]) if x["state"] in STATES else -1 for x in ticks]
    fig, ax = plt.subplots(figsize=(13, 3.8))
    ax.step(t, s, where="post", color="#333333", lw=1.2)
    for i in range(len(ticks) - 1):
        ax.axvspan(t[i], t[i + 1], color=STATE_COLOURS.get(ticks[i]["state"], "#ffffff"), alpha=0.25, lw=0)
    for x in ticks:
        if x.get("gate_passed"):
            ax.axvline(num(x["t"]), color="k", ls="--", lw=0.8)
    by_seq = {x.get("seq"): num(x["t"]) for x in ticks}
    n_drop = 0
    for d in dropouts:
        n_drop += d.get("count", 0)
        tt = by_seq.get(d["seq"][0], by_seq.get(d["seq"][0] - 1))
        if tt is not None:
            ax.plot(tt, -0.6, "rv", ms=6)
    null_frames = [num(x["t"]) for x in ticks if x.get("frame") is None and x.get("frame_error") not in (None, "no_frame")]
    if null_frames:
        ax.plot(null_frames, [-0.6] * len(null_frames), "mx", ms=5)
    ax.set_yticks(range(len(STATES)))
    ax.set_yticklabels(STATES)
    ax.set_ylim(-1, len(STATES))
    ax.set_xlabel("t [s]")
    passed = ticks[-1].get("gates_passed", 0) if ticks else 0
    ax.set_title("state timeline: %d gates passed, %d dropped (v tick dropouts, x frames not written)" % (passed, n_drop))
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_latency(ticks, out):
    stages = [s for s in STAGES if any(s in x.get("latency_ms", {}) for x in ticks)]
    if not stages:
        stages = ["total"]
    cols = 3
    rows = (len(stages) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(13, 3.2 * rows), squeeze=False)
    for k, s in enumerate(stages):
        ax = axes[k // cols][k % cols]
        v = sorted(num(x["latency_ms"][s]) for x in ticks if s in x.get("latency_ms", {})
                   and isinstance(x["latency_ms"][s], (int, float)))
        if v:
            hi = max(v[-1], BUDGET_MS[s]) * 1.1
            ax.hist(v, bins=40, range=(0, hi), color="#4090e0")
            p50, p99 = v[len(v) // 2], v[min(len(v) - 1, int(0.99 * len(v)))]
            over = sum(1 for x in v if x > BUDGET_MS[s])
            ax.set_title("%s: p50 %.3f p99 %.3f max %.3f ms, %d over" % (s, p50, p99, v[-1], over), fontsize=9)
        ax.axvline(BUDGET_MS[s], color="r", ls="--", lw=1.2, label="budget %.1f ms" % BUDGET_MS[s])
        ax.set_xlabel("ms")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    for k in range(len(stages), rows * cols):
        axes[k // cols][k % cols].axis("off")
    fig.suptitle("per-stage latency against the seed budgets (%d ticks)" % len(ticks))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_commands(ticks, out):
    t = [num(x["t"]) for x in ticks]
    fig, axes = plt.subplots(4, 1, figsize=(13, 8), sharex=True)
    for ax, k in zip(axes, ["throttle", "roll", "pitch", "yaw"]):
        ax.plot(t, [num(x["cmd"][k]) for x in ticks], lw=1.2, label="cmd (guarded)")
        if ticks and "cmd_raw" in ticks[0]:
            ax.plot(t, [num(x["cmd_raw"][k]) if "cmd_raw" in x else float("nan") for x in ticks], lw=0.8, ls="--",
                    alpha=0.8, label="cmd_raw")
        ax.set_ylabel(k)
        ax.set_ylim(-0.05 if k == "throttle" else -1.05, 1.05)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("command traces (normalised)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    meta, ticks, dropouts = read_run(a.run)
    if not ticks:
        print("plot_run: %s has no tick lines" % a.run, file=sys.stderr)
        return 1
    os.makedirs(a.out, exist_ok=True)
    outs = {name: os.path.join(a.out, name + ".png") for name in ["trajectory", "states", "latency", "commands"]}
    plot_trajectory(meta, ticks, outs["trajectory"])
    plot_states(ticks, dropouts, outs["states"])
    plot_latency(ticks, outs["latency"])
    plot_commands(ticks, outs["commands"])
    print("plots for %s (%d ticks, host %s):" % (a.run, len(ticks), meta.get("host", "?")))
    for p in outs.values():
        print("  " + p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
