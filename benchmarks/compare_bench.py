"""Per-step cost of each architecture in the simulation loop (objects switching mid-movement).

Prints, per architecture, the wall time of a learning movement and of a query movement, the
real-time factor (simulated s / wall s) and the ratio to PD alone measured in the same run.
Run: /work/venv/bin/python benchmarks/compare_bench.py [duration_s]
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from motorlearn.experiments.compare import ARCHITECTURES, _schedule, load_compare_config, make_model
from motorlearn.experiments.protocol import build_setup, make_plant, ou_desired
from motorlearn.loop import run_movement


def main() -> None:
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 5.0
    cfg = load_compare_config()
    setup = build_setup(cfg.protocol, 0)
    rng = np.random.default_rng(0)
    traj = ou_desired(cfg.protocol, duration, rng)
    sched, ids = _schedule(duration, (0.3, 0.8), setup.objects, rng)
    plant = make_plant(cfg.protocol, setup.arm, setup.objects[ids[0]])
    ctrl = setup.base.scaled(4.0)
    run_movement(plant, traj, ctrl, None, environment_schedule=sched)  # warm-up
    t0 = time.perf_counter()
    run_movement(plant, traj, ctrl, None, environment_schedule=sched)
    pd_wall = time.perf_counter() - t0
    print(f"load average {os.getloadavg()[0]:.2f}; {duration:.1f} s movement, objects switching")
    print(f"{'architecture':16s} {'learn [s]':>10s} {'x real time':>12s} {'query [s]':>10s} "
          f"{'learn / PD alone':>17s}")
    print(f"{'PD alone':16s} {pd_wall:10.3f} {duration / pd_wall:12.1f} {pd_wall:10.3f} {1.0:17.1f}")
    for arch in ARCHITECTURES:
        model = make_model(arch, cfg, 0)
        short = traj.t.size // 10
        from motorlearn.trajectory import DesiredTrajectory

        warm = DesiredTrajectory(traj.t[:short], traj.position[:short], traj.velocity[:short],
                                 traj.acceleration[:short])
        model.start_session(run_movement(plant, warm, ctrl, None).x)
        warm_sched = [(0.0, setup.objects[0]), (warm.t[short // 2], setup.objects[1])]
        run_movement(plant, warm, ctrl, model, learn=True)  # JIT warm-up, compiled path
        run_movement(plant, warm, ctrl, model, learn=True, environment_schedule=warm_sched)
        t0 = time.perf_counter()
        run_movement(plant, traj, ctrl, model, learn=True, environment_schedule=sched)
        learn_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_movement(plant, traj, ctrl, model, learn=False, environment_schedule=sched)
        query_wall = time.perf_counter() - t0
        print(f"{arch:16s} {learn_wall:10.3f} {duration / learn_wall:12.1f} {query_wall:10.3f} "
              f"{learn_wall / pd_wall:17.1f}")


if __name__ == "__main__":
    main()
