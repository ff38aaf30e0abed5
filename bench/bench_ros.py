"""The ROS 2 bag, the Foxglove MCAP file and ``ntrailer replay`` of the paper's run.

Run: python bench/bench_ros.py [--repeats N] [--duration S]

The paper's run with the slip pulse and the ``model`` estimator (20 s at 1 kHz, every
sample: 20 001 samples) is simulated once; then, best of N each, in this process:

- ``write_rosbag``: the bag (``--rosbag``: 100 000 messages) and its size;
- ``write_mcap``: the Foxglove file (``--mcap``) and its size;
- ``read_log``: the bag's pose and hitch angles onto the sample grid (``replay``'s
  reading), and ``replay``: the controller's compiled step on every sample;
- the whole ``ntrailer replay --bag`` command as a child process (its interpreter start
  and imports included).

Targets (issue 25): a bag and an MCAP file in under 5 s each, a 20 s log replayed in
under 1 s. The machine is shared: read each figure as a best case (docs/ros.md).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import SRC, best_of, machine

sys.path.insert(0, str(SRC))

import ntrailer as nt  # noqa: E402
from ntrailer.io.foxglove import write_mcap  # noqa: E402
from ntrailer.io.replay import read_log, replay  # noqa: E402
from ntrailer.io.rosbag import write_rosbag  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=20.0)
    args = ap.parse_args()
    print(machine())
    flags = ["--slip", "paper", "--estimator", "model", "--duration", str(args.duration)]
    config = nt.RunConfig(slip="paper", estimator="model", duration=args.duration)
    result = nt.simulate(config)
    work = Path(tempfile.mkdtemp(prefix="ntrailer-bench-ros-"))
    try:
        bag = work / "bag"

        def bag_once() -> None:
            shutil.rmtree(bag, ignore_errors=True)
            write_rosbag(result, bag)

        t_bag = best_of(bag_once, args.repeats)
        size_bag = sum(f.stat().st_size for f in bag.iterdir())
        t_mcap = best_of(lambda: write_mcap(result, work / "run.mcap"), args.repeats)
        size_mcap = (work / "run.mcap").stat().st_size
        read_log(bag, config)  # numba's cache and the imports, once
        replay(config, read_log(bag, config))
        t_read = best_of(lambda: read_log(bag, config), args.repeats)
        log = read_log(bag, config)
        t_replay = best_of(lambda: replay(config, log), args.repeats)
        cpu = []  # the processor time of reading and replaying: what the load does not add
        for _ in range(args.repeats):
            c0 = time.process_time()
            replay(config, read_log(bag, config))
            cpu.append(time.process_time() - c0)
        env = {**os.environ, "PYTHONPATH": str(SRC)}
        cmd = [sys.executable, "-m", "ntrailer.cli", "replay", "--bag", str(bag), *flags, "-q"]

        def command() -> None:
            subprocess.run(cmd, check=True, env=env)

        t_cmd = best_of(command, args.repeats)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import ntrailer.cli"], check=True, env=env)
        t_start = time.perf_counter() - t0
    finally:
        shutil.rmtree(work, ignore_errors=True)
    samples = len(result.t)
    print(f"the paper's run with slip: {samples} samples ({args.duration:g} s at 1 kHz)")
    print(f"  write_rosbag  {t_bag:6.2f} s   {size_bag / 1e6:6.1f} MB (target < 5 s)")
    print(f"  write_mcap    {t_mcap:6.2f} s   {size_mcap / 1e6:6.1f} MB (target < 5 s)")
    print(f"  read_log      {t_read:6.2f} s")
    print(
        f"  replay        {t_replay:6.2f} s   read + replay {t_read + t_replay:.2f} s "
        "(target < 1 s)"
    )
    print(f"  read + replay, processor time {min(cpu):.2f} s")
    print(
        f"  ntrailer replay --bag (whole command) {t_cmd:.2f} s; of it, python + import "
        f"{t_start:.2f} s"
    )


if __name__ == "__main__":
    main()
