"""The process runtime's goals, measured on loopback (docs/runtime.md, "Measured").

    python benchmarks/runtime.py agree    # processes vs simulator, 10 robots, 5 seeds
    python benchmarks/runtime.py faults   # 20 robots, 30 % killed at once, 20 % loss, even mode
    python benchmarks/runtime.py attack   # 1000 of each bad kind into a running swarm
    python benchmarks/runtime.py scale    # the largest swarm held at 10 Hz, < 5 % deadlines missed
    python benchmarks/runtime.py decide   # one robot's decision time vs N, 8 neighbours heard
    python benchmarks/runtime.py all

Each writes its rows into benchmarks/runtime-results.json (with the CPU it ran on) and prints
them. Runs use ``swarmband.runtime.launch.run_swarm`` (what ``swarmband swarm`` runs) and
``swarmband.simulate`` for the simulator's side.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model

import swarmband as sb
from swarmband.fields import elliptic_distance, to_formation_frame
from swarmband.runtime.controller import RobotController
from swarmband.runtime.faults import Attack, Faults, Kill
from swarmband.runtime.launch import SwarmOptions, run_swarm
from swarmband.workflow import prepare

OUT = Path(__file__).with_name("runtime-results.json")
METRICS = ("band_fraction_final", "time_to_band", "spacing_cv")


def save(name: str, doc: dict[str, Any]) -> None:
    data = json.loads(OUT.read_text()) if OUT.is_file() else {}
    data[name] = {**doc, "cpu": cpu_model(), "date": time.strftime("%Y-%m-%d")}
    OUT.write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps({name: data[name]}, indent=2))


def swarm(name: str, ov: dict[str, Any], seed: int, scale: float, **kw: Any) -> Any:
    plan = prepare(name, ov, seed)
    return run_swarm(plan, SwarmOptions(time_scale=scale, **kw))


def agree(seeds: int = 5) -> None:
    """paper-circle (10 robots) with the comms model of Section VI (0.5 s period, 0.1 s
    latency, 10 % loss) in both the simulator and the processes."""
    ov = {"sim.duration": 60.0, "comms.period": 0.5, "comms.latency": 0.1, "comms.loss": 0.1}
    rows = []
    for s in range(seeds):
        sim = sb.simulate("paper-circle", ov, seed=s).metrics
        live = swarm("paper-circle", ov, s, 4.0)
        m = live.result.metrics
        rows.append({
            "seed": s, **{f"sim_{k}": sim[k] for k in METRICS},
            **{f"proc_{k}": m[k] for k in METRICS},
            "deadline_miss_fraction": live.runtime["deadline_miss_fraction"],
        })  # fmt: skip
        print(rows[-1], flush=True)
    mean = {
        k: (float(np.mean([r[f"sim_{k}"] for r in rows])),
            float(np.mean([r[f"proc_{k}"] for r in rows])))
        for k in METRICS
    }  # fmt: skip
    rel = {k: abs(b - a) / abs(a) if a else abs(b - a) for k, (a, b) in mean.items()}
    save("agree", {"scenario": "paper-circle", "overrides": ov, "time_scale": 4.0, "rows": rows,
                   "mean_sim_proc": mean, "relative_difference": rel,
                   "goal_within_10pct": all(v <= 0.10 for v in rel.values())})  # fmt: skip


def _reform(traj: Any, after: float) -> float:
    """Seconds after ``after`` from which every active robot stays in the band (inf: not by
    the end)."""
    f = traj.formation
    c = np.stack([f["xc"], f["yc"]], axis=-1)[:, None, :]
    r = elliptic_distance(to_formation_frame(traj.pos, c, f["phi"][:, None]), f["gamma"][:, None])
    lo, hi = (f["R_star"] - f["dR_in"])[:, None], (f["R_star"] + f["dR_out"])[:, None]
    ok = np.all(~traj.active | ((r >= lo) & (r <= hi)), axis=1)
    bad = [k for k in np.nonzero(traj.t > after)[0] if not ok[k]]
    if not bad:
        return 0.0
    if bad[-1] + 1 >= len(traj.t):
        return float("inf")
    return float(traj.t[bad[-1] + 1] - after)


def faults() -> None:
    """even-circle with 20 unicycles: 30 % killed at once at t = 100 s, 20 % packet loss.
    Re-formed: every active robot in the band again (``back_in_band_s``) and spacing_cv <=
    0.05 (``respread_s``, the metric ``respread_time``), each from the kill."""
    ov = {"swarm.n_robots": 20, "sim.duration": 170.0}
    kill_t = 100.0
    live = swarm("even-circle", ov, 0, 1.5, rate=10.0,
                 faults=Faults(kills=(Kill(0.3, kill_t),), loss=0.2))  # fmt: skip
    rt, m, traj = live.runtime, live.result.metrics, live.result.trajectory
    killed = {int(i) for i in rt["killed"]}
    timeout = live.result.spec.comms.timeout
    late, unnoticed = [], {}
    for i, a in rt["agents"].items():
        if int(i) in killed:
            continue
        seen = {j: t for j, t, _ in a["failures_noticed"] if j in killed and t >= kill_t}
        late.append(max((seen.get(j, float("inf")) - kill_t for j in killed), default=0.0))
        if set(seen) != killed:
            unnoticed[i] = {"missing": sorted(killed - set(seen)), "noticed": a["failures_noticed"]}
    reform = _reform(traj, kill_t)
    save("faults", {
        "scenario": "even-circle", "overrides": ov, "kill": f"30%@{kill_t:g}", "loss": 0.2,
        "time_scale": 1.5, "rate_hz": 10.0, "killed": sorted(killed),
        "slowest_notice_s": max(late), "timeout_s": timeout, "unnoticed": unnoticed,
        "survivors_reporting": len(late),
        "back_in_band_s": reform, "respread_s": m["respread_time"],
        "band_fraction_final": m["band_fraction_final"],
        "spacing_cv": m["spacing_cv"], "collisions": m["collisions"],
        "min_separation": m["min_separation"],
        "deadline_miss_fraction": rt["deadline_miss_fraction"],
        "goal": {"notice_within_timeout": max(late) <= timeout,
                 "reform_within_60s": max(reform, m["respread_time"]) <= 60,
                 "spacing_cv_le_0.05": m["spacing_cv"] <= 0.05,
                 "no_contacts": m["collisions"] == 0},
    })  # fmt: skip


def attack() -> None:
    """paper-circle, 60 s at 4x: 1000 messages of each bad kind from t = 20 s, against the
    same run without them."""
    ov = {"sim.duration": 60.0}
    clean = swarm("paper-circle", ov, 0, 4.0)
    hit = swarm("paper-circle", ov, 0, 4.0, faults=Faults(attacks=(Attack(1000, 20.0, 10.0),)))
    rt = hit.runtime
    sent = rt["attack_sent"]
    per_agent = {i: sum(a["drops"].values()) for i, a in rt["agents"].items()}
    a, b = clean.result.metrics, hit.result.metrics
    rel = {k: abs(b[k] - a[k]) / abs(a[k]) if a[k] else abs(b[k] - a[k]) for k in METRICS}
    save("attack", {
        "scenario": "paper-circle", "time_scale": 4.0, "sent": sent,
        "recorder_drops": {
            k: v for k, v in rt["recorder"].items() if k not in ("messages", "accepted")
        },
        "agent_drops_min": min(per_agent.values()), "agent_drops_max": max(per_agent.values()),
        "clean": {k: a[k] for k in METRICS}, "attacked": {k: b[k] for k in METRICS},
        "relative_difference": rel,
        "deadline_miss_fraction": rt["deadline_miss_fraction"],
        "goal": {"every_one_dropped": min(per_agent.values()) >= sum(sent.values()),
                 "metrics_within_10pct": all(v <= 0.10 for v in rel.values())},
    })  # fmt: skip


def scale(sizes: tuple[int, ...] = (10, 20, 30, 40, 60, 80)) -> None:
    """paper-circle with N robots, 20 s in real time at 10 Hz: deadlines missed, CPU and
    memory per agent, until more than 5 % are missed."""
    rows = []
    for n in sizes:
        ov = {"swarm.n_robots": n, "sim.duration": 20.0, "init.spread": 6.0 * n**0.5}
        live = swarm("paper-circle", ov, 0, 1.0, rate=10.0)
        rt = live.runtime
        ag = [a for a in rt["agents"].values() if a["reported"]]
        rows.append({
            "n": n, "deadline_miss_fraction": rt["deadline_miss_fraction"],
            "cpu_s_per_agent_per_s": float(np.mean([a["cpu_s"] for a in ag])) / 20.0,
            "max_rss_mb_per_agent": float(np.mean([a["max_rss_mb"] for a in ag])),
            "pss_mb_per_agent": float(np.mean([a.get("pss_mb", float("nan")) for a in ag])),
            "agents_reporting": rt["agents_reported"],
        })  # fmt: skip
        print(rows[-1], flush=True)
        if rt["deadline_miss_fraction"] > 0.05:
            break
    held = [r["n"] for r in rows if r["deadline_miss_fraction"] < 0.05]
    save("scale", {"scenario": "paper-circle", "rate_hz": 10.0, "rows": rows,
                   "largest_held": max(held) if held else None})  # fmt: skip


def decide(sizes: tuple[int, ...] = (10, 40, 100, 200, 1000), heard: int = 8) -> None:
    """One robot's decision (:meth:`RobotController.decide`) per step, median of 200 steps,
    for N robots known to the scenario of which robot 0 hears its ``heard`` nearest: the
    paper's field (paper-circle) and the even mode (even-circle)."""
    rows = []
    for name in ("paper-circle", "even-circle"):
        for n in sizes:
            ov = {"swarm.n_robots": n, "init.spread": 6.0 * n**0.5}
            spec = prepare(name, ov, 0).spec
            ctl = RobotController(spec, 0)
            pos = spec.swarm.init_pos
            near = np.argsort(np.hypot(*(pos - pos[0]).T))[1 : heard + 1]
            told = {int(j): (float(pos[j, 0]), float(pos[j, 1]), 0.0) for j in near}
            own = ctl.start_pose()
            times = []
            for k in range(220):
                t0 = time.perf_counter()
                ctl.decide(k * spec.dt, own, told, None)
                times.append(time.perf_counter() - t0)
            rows.append({"scenario": name, "n": n, "heard": len(told),
                         "decide_us_median": 1e6 * float(np.median(times[20:]))})  # fmt: skip
            print(rows[-1], flush=True)
    save("decide", {"rows": rows})


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("which", choices=["agree", "faults", "attack", "scale", "decide", "all"])
    ap.add_argument("--sizes", default="10,20,30,40,50,60,80", help="scale: the swarm sizes")
    a = ap.parse_args(argv)
    todo = ["agree", "faults", "attack", "scale", "decide"] if a.which == "all" else [a.which]
    for w in todo:
        if w == "scale":
            scale(tuple(int(x) for x in a.sizes.split(",")))
        else:
            globals()[w]()


if __name__ == "__main__":
    main(sys.argv[1:])
