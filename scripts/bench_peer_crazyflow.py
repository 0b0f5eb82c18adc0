#!/usr/bin/env python3
"""Peer benchmark for the simulator: the `sim bench` manoeuvre flown by
crazyflow (the same lab's batched JAX simulator; `Sim`, first-principles
dynamics, Mellinger state controller, on the CPU), at several layouts of
worlds x drones per world, for the same total drone counts as ours.

What is compared with `impedancegpt sim bench` (scripts/bench-peers.sh prints
the ratio):
  * drone_steps_per_s = worlds x drones x physics steps / wall seconds of the
    timed flight (construction, JIT compilation and a warm-up flight excluded;
    the result is waited for with jax.block_until_ready);
  * the same manoeuvre: each drone starts at rest on a square grid 0.5 m apart
    at z = 0.1 m and follows start + (1, 0, 1) m along a straight ramp over the
    first 4 s (the ramp's velocity as feed-forward), then holds;
  * the same physics rate, 240 Hz, and the same position-loop rate: the state
    (position) controller at 48 Hz, as gym-pybullet-drones' and our DSL PID
    run it. The attitude and force/torque loops run at the physics rate,
    240 Hz, crazyflow's own arrangement (its default runs them at the physics
    rate): at 48 Hz, where the DSL PID runs its attitude loop, crazyflow's
    Mellinger attitude loop does not hold the cf2x_L250 (measured: the drone
    tilts over and is on the floor ~1 m from its target after 10 s;
    --attitude-hz 48 shows it). So crazyflow does 5x the attitude-control work
    per simulated second that the DSL PID does.
Differences that remain, stated in the report: crazyflow integrates in float32
(JAX's default; ours is float64), with explicit Euler (its default) and a
motor model with rotor dynamics; its drone is the cf2x_L250 (32.8 g; ours is
gym-pybullet-drones' cf2x, 27 g); it does no collision work while stepping
(contacts are computed only on request).

Three ways of driving it, all timed:
  * api:    the documented loop, per control tick sim.state_control(cmd) then
            sim.step(5), the command built by a jitted function on the device;
  * tick:   one jitted call per control tick (command + 5 physics steps);
  * flight: the whole flight in one jitted call (lax.fori_loop over control
            ticks), its fastest form.

Each timed flight is made long enough to time (at least --min-wall seconds of
wall time, the simulated length scaled from a calibration flight); the figure
is the median of --repeat flights. Prints JSON (a list of rows) on stdout.
Run it through scripts/bench-peers.sh. Not run by CI.
"""

import argparse
import contextlib
import json
import math
import os
import statistics
import sys
import tempfile
import time

PHYSICS_HZ = 240
CTRL_HZ = 48
RAMP_S = 4.0
SPACING_M = 0.5
START_Z_M = 0.1


def starts_of(n):
    """Drone i's start, row-major on a square grid (as src/sim/bench.rs)."""
    side = max(1, math.ceil(math.sqrt(n)))
    return [[(i % side) * SPACING_M, (i // side) * SPACING_M, START_Z_M] for i in range(n)]


def layouts_for(n):
    """(worlds, drones per world) layouts with worlds x drones = n."""
    out = [(1, n)]
    if n > 1:
        out.append((n, 1))
    r = math.isqrt(n)
    if r * r == n and r > 1 and (r, r) not in out:
        out.append((r, r))
    elif n >= 1000:
        out.append((10, n // 10))
        out.append((n // 10, 10))
    return out


class Flight:
    def __init__(self, worlds, drones, attitude_hz, drone_name):
        import jax
        import jax.numpy as jnp
        import crazyflow.sim.functional as F
        from crazyflow.control import Control
        from crazyflow.dynamics import Dynamics
        from crazyflow.sim import Sim

        self.jax, self.jnp = jax, jnp
        self.worlds, self.drones = worlds, drones
        t0 = time.perf_counter()
        sim = Sim(
            n_worlds=worlds,
            n_drones=drones,
            drone=drone_name,
            dynamics=Dynamics.first_principles,
            control=Control.state,
            freq=PHYSICS_HZ,
            state_freq=CTRL_HZ,
            attitude_freq=attitude_hz,
            force_torque_freq=attitude_hz,
            device="cpu",
        )
        starts = jnp.broadcast_to(jnp.asarray(starts_of(drones), dtype=jnp.float32),
                                  (worlds, drones, 3))
        sim.data = sim.data.replace(states=sim.data.states.replace(pos=starts))
        sim.build_default_data()
        self.build_s = time.perf_counter() - t0
        self.sim = sim
        self.starts = starts
        self.data0 = sim.data
        self.substeps = PHYSICS_HZ // CTRL_HZ
        ramp = jnp.asarray([1.0, 0.0, 1.0], dtype=jnp.float32)
        substeps = self.substeps
        step = sim._step

        def command(k):
            t = k / CTRL_HZ
            u = jnp.minimum(t / RAMP_S, 1.0)
            vel = jnp.where(t < RAMP_S, ramp / RAMP_S, jnp.zeros(3, dtype=jnp.float32))
            cmd = jnp.zeros((worlds, drones, 16), dtype=jnp.float32)
            cmd = cmd.at[..., 0:3].set(starts + ramp * u)
            cmd = cmd.at[..., 3:6].set(jnp.broadcast_to(vel, (worlds, drones, 3)))
            cmd = cmd.at[..., 12].set(1.0)  # identity quaternion (x, y, z, w)
            return cmd

        def tick(data, k):
            data = F.state_control(data, command(k))
            return step(data, n_steps=substeps)

        def flight(data, ticks):
            return jax.lax.fori_loop(0, ticks, lambda k, d: tick(d, k), data)

        self.command = jax.jit(command)
        self.tick = jax.jit(tick)
        self.flight = jax.jit(flight)

    def run(self, mode, ticks):
        """Fly `ticks` control ticks from the start; (wall s, cpu s, data)."""
        jax = self.jax
        sim = self.sim
        sim.data = self.data0
        jax.block_until_ready(sim.data)
        t0, c0 = time.perf_counter(), time.process_time()
        if mode == "api":
            for k in range(ticks):
                sim.state_control(self.command(k))
                sim.step(self.substeps)
            data = sim.data
        elif mode == "tick":
            data = self.data0
            for k in range(ticks):
                data = self.tick(data, k)
        else:
            data = self.flight(self.data0, ticks)
        jax.block_until_ready(data)
        return time.perf_counter() - t0, time.process_time() - c0, data

    def final_error(self, data):
        import numpy as np
        target = np.asarray(self.starts) + np.array([1.0, 0.0, 1.0])
        err = np.linalg.norm(np.asarray(data.states.pos) - target, axis=-1)
        return float(np.nanmax(err)) if np.isfinite(err).all() else float("inf")


def measure(fl, mode, repeat, min_wall, max_seconds):
    # JIT warm-up (compiles every path the timed flights take).
    t0 = time.perf_counter()
    fl.run(mode, 2)
    compile_s = time.perf_counter() - t0
    # Calibrate: 10 simulated seconds, then scale so a flight lasts >= min_wall.
    ticks = 10 * CTRL_HZ
    wall, _, _ = fl.run(mode, ticks)
    if wall < min_wall:
        ticks = int(math.ceil(ticks * 1.3 * min_wall / max(wall, 1e-6)))
    ticks = max(ticks, int(RAMP_S * CTRL_HZ) + CTRL_HZ)
    ticks = min(ticks, int(max_seconds * CTRL_HZ))
    walls, cpus, data = [], [], None
    for _ in range(repeat):
        w, c, data = fl.run(mode, ticks)
        walls.append(w)
        cpus.append(c)
    n = fl.worlds * fl.drones
    physics_steps = ticks * fl.substeps
    wall = statistics.median(walls)
    cpu = statistics.median(cpus)
    return {
        "worlds": fl.worlds,
        "drones_per_world": fl.drones,
        "drones": n,
        "mode": mode,
        "seconds": physics_steps / PHYSICS_HZ,
        "physics_steps": physics_steps,
        "repeat": repeat,
        "wall_s": wall,
        "wall_s_all": walls,
        "wall_s_min": min(walls),
        "cpu_s": cpu,
        "drone_steps_per_s": n * physics_steps / wall,
        "drone_steps_per_s_all": [n * physics_steps / w for w in walls],
        "drone_steps_per_cpu_s": n * physics_steps / cpu if cpu > 0 else None,
        "build_s": fl.build_s,
        "compile_s": compile_s,
        "final_error_m": fl.final_error(data),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--drones", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--modes", nargs="+", choices=["api", "tick", "flight"],
                    default=["api", "tick", "flight"])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--min-wall", type=float, default=0.2,
                    help="each timed flight lasts at least this many wall seconds")
    ap.add_argument("--max-seconds", type=float, default=20000.0,
                    help="longest simulated flight")
    ap.add_argument("--attitude-hz", type=int, default=PHYSICS_HZ,
                    help="attitude and force/torque controller rate [default: the physics "
                    "rate, as crazyflow's own default]")
    ap.add_argument("--drone", default="cf2x_L250")
    ap.add_argument("--out", help="write the JSON here instead of stdout")
    args = ap.parse_args()

    out = os.path.abspath(args.out) if args.out else None
    # mujoco writes its warnings to MUJOCO_LOG.TXT in the working directory:
    # keep that out of the repo.
    os.chdir(tempfile.gettempdir())
    # mujoco prints import notes on stdout: keep stdout for the JSON.
    with contextlib.redirect_stdout(sys.stderr):
        doc = run(args)
    text = json.dumps(doc, indent=2)
    if out:
        with open(out, "w") as f:
            f.write(text + "\n")
    else:
        print(text)


def run(args):
    import importlib.metadata

    import jax

    rows = []
    info = {
        "crazyflow": importlib.metadata.version("crazyflow"),
        "jax": jax.__version__,
        "backend": jax.default_backend(),
        "devices": [str(d) for d in jax.devices()],
        "x64": bool(jax.config.jax_enable_x64),
        "physics_hz": PHYSICS_HZ,
        "ctrl_hz": CTRL_HZ,
        "attitude_hz": args.attitude_hz,
        "drone": args.drone,
    }
    for n in args.drones:
        for worlds, drones in layouts_for(n):
            fl = Flight(worlds, drones, args.attitude_hz, args.drone)
            for mode in args.modes:
                r = measure(fl, mode, args.repeat, args.min_wall, args.max_seconds)
                rows.append(r)
                print(f"crazyflow {worlds}x{drones} {mode}: {r['drone_steps_per_s']:.0f} "
                      f"drone-steps/s over {r['seconds']:.0f} s simulated, "
                      f"final error {r['final_error_m']:.4f} m (compile {r['compile_s']:.1f} s)",
                      file=sys.stderr)
            del fl
    return {"info": info, "rows": rows}


if __name__ == "__main__":
    main()
