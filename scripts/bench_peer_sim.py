#!/usr/bin/env python3
"""Peer benchmark for the simulator: the `sim bench` manoeuvre flown by
gym-pybullet-drones (CtrlAviary + DSLPIDControl, cf2x, 240 Hz physics, 48 Hz
control, no GUI, no obstacles) and by our binary, side by side, in one run.

The manoeuvre (docs/sim-reference.md): N drones start at rest on a square grid
0.5 m apart at z = 0.1 m; each follows its start + (1, 0, 1) m along a straight
ramp over the first 4 s (the ramp's velocity as feed-forward), then holds.
drone_steps_per_s = N x physics steps / wall seconds of the flight loop
(environment construction excluded); the peer's figure per CPU second is
also printed (it runs on one thread), as wall time on a shared machine is noisy.

Each figure is the median of --repeat flights. The peer flies --seconds
simulated seconds; ours is so fast that 10 s of 10 drones take about a
millisecond, a figure that swings by 2x, so each of our flights is made at
least --min-wall seconds long (its simulated length scaled up from a
calibration flight of --seconds). Our CPU time is the whole `sim bench`
process's (user + sys, every thread, start-up included), from
getrusage(RUSAGE_CHILDREN); the peer's is time.process_time() over its flight
loop. --one-thread also flies ours with RAYON_NUM_THREADS=1.

Run it through scripts/bench-peer-sim.sh (it makes the venv outside the repo
and builds the release binary). Not run by CI.
"""

import argparse
import contextlib
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

PHYSICS_HZ = 240
CTRL_HZ = 48
RAMP = np.array([1.0, 0.0, 1.0])
RAMP_S = 4.0
MAX_SECONDS = 3600.0


def starts_of(n):
    side = max(1, math.ceil(math.sqrt(n)))
    return np.array([[(i % side) * 0.5, (i // side) * 0.5, 0.1] for i in range(n)])


def target_at(start, k):
    t = k / CTRL_HZ
    if t < RAMP_S:
        return start + RAMP * (t / RAMP_S), RAMP / RAMP_S
    return start + RAMP, np.zeros(3)


def run_peer(n, seconds, physics_name):
    from gym_pybullet_drones.control.DSLPIDControl import DSLPIDControl
    from gym_pybullet_drones.envs.CtrlAviary import CtrlAviary
    from gym_pybullet_drones.utils.enums import DroneModel, Physics

    physics = {"pyb": Physics.PYB, "dyn": Physics.DYN}[physics_name]
    starts = starts_of(n)
    env = CtrlAviary(
        drone_model=DroneModel.CF2X,
        num_drones=n,
        initial_xyzs=starts,
        initial_rpys=np.zeros((n, 3)),
        physics=physics,
        pyb_freq=PHYSICS_HZ,
        ctrl_freq=CTRL_HZ,
        gui=False,
        record=False,
        obstacles=False,
        user_debug_gui=False,
    )
    ctrls = [DSLPIDControl(drone_model=DroneModel.CF2X) for _ in range(n)]
    obs, _ = env.reset()
    action = np.zeros((n, 4))
    ctrl_steps = int(round(seconds * CTRL_HZ))
    t0 = time.perf_counter()
    c0 = time.process_time()
    for k in range(ctrl_steps):
        for j in range(n):
            pos, vel = target_at(starts[j], k)
            action[j, :], _, _ = ctrls[j].computeControlFromState(
                control_timestep=env.CTRL_TIMESTEP,
                state=obs[j],
                target_pos=pos,
                target_rpy=np.zeros(3),
                target_vel=vel,
            )
        obs, _, _, _, _ = env.step(action)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    final = max(float(np.linalg.norm(obs[j][0:3] - (starts[j] + RAMP))) for j in range(n))
    env.close()
    physics_steps = ctrl_steps * (PHYSICS_HZ // CTRL_HZ)
    sim_s = physics_steps / PHYSICS_HZ
    return {
        "drones": n,
        "seconds": sim_s,
        "physics": physics_name,
        "wall_s": wall,
        "cpu_s": cpu,
        "drone_steps_per_s": n * physics_steps / wall,
        # CPU time of the (single-threaded) peer: less sensitive to a busy machine.
        "drone_steps_per_cpu_s": n * physics_steps / cpu,
        "real_time_factor": sim_s / wall,
        "final_error_m": final,
    }


def cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def ours_cmd(binary, n, seconds, physics_name):
    return [binary, "--json", "sim", "bench", "--drones", str(n), "--seconds",
            f"{seconds:g}", "--physics", physics_name]


def run_ours(binary, n, seconds, physics_name, threads=None):
    """One `sim bench` process: its JSON report, plus its CPU seconds."""
    env = dict(os.environ)
    if threads:
        env["RAYON_NUM_THREADS"] = str(threads)
    c0 = cpu_children()
    out = subprocess.run(ours_cmd(binary, n, seconds, physics_name),
                         check=True, capture_output=True, text=True, env=env)
    report = json.loads(out.stdout)
    report["cpu_s"] = cpu_children() - c0
    return report


def median_of(runs, key):
    return statistics.median(r[key] for r in runs)


def run_ours_timed(binary, n, seconds, physics_name, repeat, min_wall, threads=None):
    """Our figure: calibrate with `seconds`, lengthen the flight until it lasts
    at least min_wall seconds, then the median of `repeat` flights."""
    cal = run_ours(binary, n, seconds, physics_name, threads)
    if cal["wall_s"] < min_wall:
        # Whole control ticks: sim bench rounds seconds x 48 Hz.
        ticks = math.ceil(seconds * CTRL_HZ * 1.3 * min_wall / max(cal["wall_s"], 1e-9))
        # `sim bench` accepts at most MAX_SECONDS (src/commands/sim.rs).
        seconds = min(ticks / CTRL_HZ, MAX_SECONDS)
    runs = [run_ours(binary, n, seconds, physics_name, threads) for _ in range(repeat)]
    steps = runs[0]["physics_steps"] * n
    out = dict(runs[-1])
    out.update({
        "repeat": repeat,
        "command": " ".join(ours_cmd("impedancegpt", n, seconds, physics_name)),
        "rayon_threads": threads or "default",
        "min_wall": min_wall,
        "calibration_s": cal["seconds"],
        "wall_s": median_of(runs, "wall_s"),
        "wall_s_all": [r["wall_s"] for r in runs],
        "wall_s_min": min(r["wall_s"] for r in runs),
        "cpu_s": median_of(runs, "cpu_s"),
        "drone_steps_per_s": median_of(runs, "drone_steps_per_s"),
        "drone_steps_per_s_all": [r["drone_steps_per_s"] for r in runs],
        "drone_steps_per_cpu_s": statistics.median(steps / r["cpu_s"] for r in runs),
        "final_error_m": max(r["final_error_m"] for r in runs),
    })
    return out


def run_peer_timed(n, seconds, physics_name, repeat):
    runs = []
    for _ in range(repeat):
        # The peer prints its parameters on stdout: keep stdout for our table/JSON.
        with contextlib.redirect_stdout(sys.stderr):
            runs.append(run_peer(n, seconds, physics_name))
    out = dict(runs[-1])
    out.update({
        "repeat": repeat,
        "wall_s": median_of(runs, "wall_s"),
        "wall_s_all": [r["wall_s"] for r in runs],
        "cpu_s": median_of(runs, "cpu_s"),
        "drone_steps_per_s": median_of(runs, "drone_steps_per_s"),
        "drone_steps_per_s_all": [r["drone_steps_per_s"] for r in runs],
        "drone_steps_per_cpu_s": median_of(runs, "drone_steps_per_cpu_s"),
        "real_time_factor": median_of(runs, "real_time_factor"),
        "final_error_m": max(r["final_error_m"] for r in runs),
    })
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--binary", default="target/release/impedancegpt")
    ap.add_argument("--drones", type=int, nargs="+", default=[10])
    ap.add_argument("--ours-only-drones", type=int, nargs="*", default=[],
                    help="drone counts flown by ours alone (the peer would take minutes)")
    ap.add_argument("--seconds", type=float, default=10.0,
                    help="simulated seconds of the peer's flights (and of our calibration)")
    ap.add_argument("--physics", choices=["pyb", "dyn"], nargs="+", default=["pyb", "dyn"])
    ap.add_argument("--repeat", type=int, default=3, help="peer flights per figure")
    ap.add_argument("--ours-repeat", type=int, default=5, help="our flights per figure")
    ap.add_argument("--min-wall", type=float, default=0.2,
                    help="each of our timed flights lasts at least this many wall seconds")
    ap.add_argument("--one-thread", action="store_true",
                    help="also fly ours with RAYON_NUM_THREADS=1")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()

    rows = []
    for physics in args.physics:
        for n in args.drones + args.ours_only_drones:
            peer = None
            if n in args.drones:
                peer = run_peer_timed(n, args.seconds, physics, args.repeat)
            ours = run_ours_timed(args.binary, n, args.seconds, physics, args.ours_repeat,
                                  args.min_wall)
            row = {"physics": physics, "drones": n, "peer": peer, "ours": ours}
            if args.one_thread:
                row["ours_1thread"] = run_ours_timed(args.binary, n, args.seconds, physics,
                                                     args.ours_repeat, args.min_wall, 1)
            if peer:
                row["speedup"] = ours["drone_steps_per_s"] / peer["drone_steps_per_s"]
                row["speedup_cpu"] = ours["drone_steps_per_cpu_s"] / peer["drone_steps_per_cpu_s"]
                if args.one_thread:
                    one = row["ours_1thread"]
                    row["speedup_1thread"] = (one["drone_steps_per_s"]
                                              / peer["drone_steps_per_s"])
                    row["speedup_cpu_1thread"] = (one["drone_steps_per_cpu_s"]
                                                  / peer["drone_steps_per_cpu_s"])
            rows.append(row)
            print(f"done: {physics} N={n}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'physics':8} {'N':>6} {'peer steps/s':>14} {'peer /cpu-s':>12} {'ours steps/s':>14} "
          f"{'ours /cpu-s':>12} {'speedup':>9} {'per cpu-s':>9} {'peer final err':>15} "
          f"{'ours final err':>15}")
    for r in rows:
        p, o = r["peer"], r["ours"]
        def f(x, w, spec):
            return f"{x:>{w}{spec}}" if x is not None else f"{'-':>{w}}"
        print(f"{r['physics']:8} {r['drones']:>6} "
              f"{f(p and p['drone_steps_per_s'], 14, '.0f')} "
              f"{f(p and p['drone_steps_per_cpu_s'], 12, '.0f')} "
              f"{o['drone_steps_per_s']:>14.0f} {o['drone_steps_per_cpu_s']:>12.0f} "
              f"{f(r.get('speedup'), 8, '.0f')}x {f(r.get('speedup_cpu'), 8, '.0f')}x "
              f"{f(p and p['final_error_m'], 14, '.4f')}m {o['final_error_m']:>14.4f}m")
    print(f"(medians: peer of {args.repeat} flights of {args.seconds:g} s; ours of "
          f"{args.ours_repeat} flights of >= {args.min_wall:g} s wall each)")


if __name__ == "__main__":
    main()
