"""Long runs stay in bounded memory: the longest run the step limit allows."""

import subprocess
import sys
from pathlib import Path

import pytest

CODE = """
from semiactive import simulate
from semiactive.sim.timegrid import MAX_STEPS
from semiactive.models.roads import make_road
res = simulate(make_road({road!r}, seed=0), duration=MAX_STEPS * {dt}, dt={dt})
assert res.t.size <= 1_000_000 and res.notes, res.notes
# the peak of this process's own memory: VmHWM starts anew with the program, while ru_maxrss
# keeps the peak of the process it was forked from (a pytest worker of a gigabyte or more)
status = open("/proc/self/status").read().split("VmHWM:")[1]
print(int(status.split()[0]))  # kB
"""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="VmHWM is Linux's /proc")
@pytest.mark.parametrize("road, dt", [("paper", 1e-4), ("iso-C", 1e-3)])
def test_peak_memory_of_the_longest_run_is_under_1_gib(road, dt):
    """5e7 steps (5000 s at 1e-4 s; 50 000 s at 1e-3 s, where the road itself is 5e7 samples
    long): the whole process peaks below 1 GiB (its VmHWM, in a fresh subprocess)."""
    out = subprocess.run([sys.executable, "-c", CODE.format(road=road, dt=dt)],
                         capture_output=True, text=True, check=True)  # fmt: skip
    peak_mib = int(out.stdout.split()[-1]) / 1024
    assert peak_mib < 1024, peak_mib
