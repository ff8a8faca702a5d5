"""Worker processes end with the run that started them: a run killed by a signal (SIGTERM from a
batch system, kill, SIGKILL) leaves no worker computing on for no one."""
import os
import signal
import subprocess
import sys
import time

import pytest

UNIT = '''
import os, time
def unit(folder, k):
    open(os.path.join(folder, f"pid{k}"), "w").write(str(os.getpid()))
    end = time.time() + 120
    while time.time() < end:            # a long unit, busy
        sum(range(10000))
    return k
'''
PARENT = '''
import sys
sys.path.insert(0, sys.argv[2])
from busy_unit import unit
from granbrown.engines.workers import run_units
class Bar:
    def update(self, n): pass
run_units(unit, [(sys.argv[1], 0), (sys.argv[1], 1)], 2, Bar())
'''


def _alive(pid):
    """Running, and not a zombie waiting to be reaped."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_workers_end_when_their_parent_is_killed(tmp_path, sig):
    (tmp_path / "busy_unit.py").write_text(UNIT)
    (tmp_path / "parent.py").write_text(PARENT)
    parent = subprocess.Popen([sys.executable, str(tmp_path / "parent.py"), str(tmp_path), str(tmp_path)],
                              stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while len(list(tmp_path.glob("pid*"))) < 2 and time.time() < deadline:
            time.sleep(0.1)
        pids = [int(p.read_text()) for p in tmp_path.glob("pid*")]
        assert len(pids) == 2 and all(_alive(p) for p in pids)
        parent.send_signal(sig)
        parent.wait(timeout=30)
        deadline = time.time() + 10
        while any(_alive(p) for p in pids) and time.time() < deadline:
            time.sleep(0.1)
        assert not any(_alive(p) for p in pids), f"workers {pids} outlived their parent"
    finally:
        for p in tmp_path.glob("pid*"):
            try:
                os.kill(int(p.read_text()), signal.SIGKILL)
            except (ProcessLookupError, ValueError):
                pass
        parent.kill()
