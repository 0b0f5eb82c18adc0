#!/usr/bin/env python3
"""Peer benchmark for the simulator: the `sim bench` manoeuvre flown by
gym-pybullet-drones (CtrlAviary + DSLPIDControl, cf2x, 240 Hz physics, 48 Hz
control, no GUI, no obstacles) and by our binary, side by side, in one run.

The manoeuvre (spec/sim-reference.md): N drones start at rest on a square grid
0.5 m apart at z = 0.1 m; each follows its start + (1, 0, 1) m along a straight
ramp over the first 4 s (the ramp's velocity as feed-forward), then holds.
drone_steps_per_s = N x physics steps / wall seconds of the flight loop
(environment construction excluded); the peer's figure per CPU second is
also printed (it runs on one thread), as wall time on a shared machine is noisy.

Run it through scripts/bench-peer-sim.sh (it makes the venv outside the repo
and builds the release binary). Not run by CI.
"""

import argparse
import contextlib
import json
import math
import subprocess
import sys
import time

import numpy as np

PHYSICS_HZ = 240
CTRL_HZ = 48
RAMP = np.array([1.0, 0.0, 1.0])
RAMP_S = 4.0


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


def run_ours(binary, n, seconds, physics_name):
    out = subprocess.run(
        [binary, "--json", "sim", "bench", "--drones", str(n), "--seconds", str(seconds),
         "--physics", physics_name],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--binary", default="target/release/impedancegpt")
    ap.add_argument("--drones", type=int, nargs="+", default=[10])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--physics", choices=["pyb", "dyn"], nargs="+", default=["pyb", "dyn"])
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args()

    rows = []
    for physics in args.physics:
        for n in args.drones:
            # The peer prints its parameters on stdout: keep stdout for our table/JSON.
            with contextlib.redirect_stdout(sys.stderr):
                peer = run_peer(n, args.seconds, physics)
            ours = run_ours(args.binary, n, args.seconds, physics)
            rows.append({"physics": physics, "drones": n, "peer": peer, "ours": ours,
                         "speedup": ours["drone_steps_per_s"] / peer["drone_steps_per_s"]})
            print(f"done: {physics} N={n}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"{'physics':8} {'N':>6} {'peer steps/s':>14} {'peer /cpu-s':>12} {'ours steps/s':>14} "
          f"{'speedup':>9} {'peer final err':>15} {'ours final err':>15}")
    for r in rows:
        print(f"{r['physics']:8} {r['drones']:>6} {r['peer']['drone_steps_per_s']:>14.0f} "
              f"{r['peer']['drone_steps_per_cpu_s']:>12.0f} "
              f"{r['ours']['drone_steps_per_s']:>14.0f} {r['speedup']:>8.0f}x "
              f"{r['peer']['final_error_m']:>14.4f}m {r['ours']['final_error_m']:>14.4f}m")


if __name__ == "__main__":
    main()
