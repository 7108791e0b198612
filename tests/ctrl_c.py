"""Ctrl-C as a terminal sends it, for the interrupt tests of the commands with worker processes:
the command in a process group of its own, SIGINT to the whole group."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

# SIGINT back to Python's handler first: a process started by a shell without job control (or
# by a test runner's worker) may inherit it ignored, and Python would leave it ignored
_MAIN = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
         "from semiactive.cli.main import main; sys.exit(main(sys.argv[1:]))")  # fmt: skip


class Command:
    """``semiactive ARGS`` in a new session; its stderr collected line by line."""

    def __init__(self, args, env=None) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", _MAIN, *map(str, args)], env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True)  # fmt: skip
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))

    def wait_until(self, condition, timeout: float = 120.0) -> bool:
        """Poll ``condition()`` every 20 ms; False if the command ended first (or the time
        ran out)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.proc.poll() is None:
            if condition():
                return self.proc.poll() is None
            time.sleep(0.02)
        return False

    def ctrl_c(self, timeout: float = 60.0) -> tuple[int, list[str]]:
        """SIGINT to the command's process group; its exit status and every stderr line
        (``seconds``: from the signal to the exit)."""
        t0 = time.monotonic()
        os.killpg(self.proc.pid, signal.SIGINT)
        self.proc.wait(timeout)
        self.seconds = time.monotonic() - t0
        self._reader.join(timeout)
        self.proc.stdout.close()
        return self.proc.returncode, self.lines

    def kill(self) -> None:
        """SIGKILL to the group (a test that failed must not leave a run behind)."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


def group_members(pgid: int) -> list[int]:
    """The live (not zombie) processes of process group ``pgid`` (Linux: from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # after "pid (name) "
        if fields[0] != "Z" and int(fields[2]) == pgid:
            out.append(int(d.name))
    return out


def group_ends(pgid: int, timeout: float = 10.0) -> bool:
    """Whether every process of the group is gone within ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while group_members(pgid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True
