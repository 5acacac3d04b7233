"""Benchmark: a servo ramp stepped in one ``mj_step`` call per period, or one call per step.

Both beside busy Python threads: the composed suite's situation, a node per thread, one GIL.

``mujoco.mj_step`` releases the GIL; the thread then waits to take it back while another thread
holds it, up to the interpreter's switch interval (5 ms) per call. A ramp stepped one 0.5 ms
step per call, as ``UMLMScene`` stepped it before its servo became an ``intvelocity`` actuator
(set-point ramped inside MuJoCo), pays that wait twenty times per 10 ms period.

Both ways run the same ramp of theta1 from the home pose at 0.2 rad/s, ``--periods`` periods of
``--steps`` steps each:

* per step (the baseline): the set-point is moved in Python and ``mj_step`` called once per step;
* per period: ``UMLMScene.step(steps)``, one call (two at the step that lands on the target).

Each is timed alone and beside ``--busy`` threads counting in pure Python. Printed: wall time
per simulated second and the ratios. Run: ``python bench/gil_stepping.py`` or ``make bench``.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Callable

import mujoco

from umlm_ros.sim.scene import UMLMScene

RAMP_SPEED = 0.2  # rad/s: the ramp lasts longer than the benchmark
RAMP_TARGET = math.radians(150.0)


def per_step(scene: UMLMScene, periods: int, steps: int) -> None:
    """Move the set-point in Python and call ``mj_step`` once per step (the baseline)."""
    model, data = scene.model, scene.data
    motor = model.actuator("theta1_motor").id
    setpoint = int(model.actuator_actadr[motor])
    move = RAMP_SPEED * model.opt.timestep
    data.ctrl[motor] = 0.0
    for _ in range(periods * steps):
        data.act[setpoint] = min(RAMP_TARGET, data.act[setpoint] + move)
        mujoco.mj_step(model, data)


def per_period(scene: UMLMScene, periods: int, steps: int) -> None:
    """``UMLMScene.step``: the set-point ramps inside MuJoCo, one call per period."""
    scene.command_motor(position=RAMP_TARGET, velocity=RAMP_SPEED)
    for _ in range(periods):
        scene.step(steps)


def timed(run: Callable[[UMLMScene, int, int], None], periods: int, steps: int,
          busy: int) -> float:
    """Wall time (s) of ``run`` on a fresh scene beside ``busy`` spinning threads."""
    scene = UMLMScene.from_parameters(object_name="sphere")
    stop = threading.Event()

    def spin() -> None:
        count = 0
        while not stop.is_set():
            count += 1

    threads = [threading.Thread(target=spin, daemon=True) for _ in range(busy)]
    for thread in threads:
        thread.start()
    try:
        started = time.perf_counter()
        run(scene, periods, steps)
        return time.perf_counter() - started
    finally:
        stop.set()
        for thread in threads:
            thread.join()


def main(argv: list[str] | None = None) -> None:
    """Time both ways, alone and beside busy threads, and print the ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=100, help="periods to step (default 100)")
    parser.add_argument("--steps", type=int, default=20,
                        help="steps per period (default 20: 10 ms at 0.5 ms)")
    parser.add_argument("--busy", type=int, default=1, help="busy threads beside (default 1)")
    args = parser.parse_args(argv)
    timestep = UMLMScene.from_parameters(object_name="sphere").timestep
    simulated = args.periods * args.steps * timestep
    print(f"{args.periods} periods of {args.steps} steps ({simulated:.3f} s simulated), "
          f"switch interval {1e3 * sys.getswitchinterval():.1f} ms")
    print(f"{'':24}{'alone':>14}{f'beside {args.busy} busy':>18}   (wall s per simulated s)")
    rows = {}
    for name, run in (("per step (baseline)", per_step), ("per period (UMLMScene)", per_period)):
        rows[name] = [timed(run, args.periods, args.steps, busy) / simulated
                      for busy in (0, args.busy)]
        print(f"{name:24}{rows[name][0]:14.3f}{rows[name][1]:18.3f}")
    base, ours = rows["per step (baseline)"], rows["per period (UMLMScene)"]
    print(f"ratio per step / per period: alone {base[0] / ours[0]:.2f}, "
          f"beside busy threads {base[1] / ours[1]:.2f}")


if __name__ == "__main__":
    main()
