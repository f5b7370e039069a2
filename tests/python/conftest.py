"""Shared by the Python tests: no process a test starts may outlive it.

Every process these tests start (powder, the `rerun` receivers and converter) is given
paths under pytest's base temporary directory, so one still alive after a test, with that
directory in its command line, is a process the test leaked (seen after a CI run: two
`rerun --bind ... --save` receivers still running, parent 1, because the signal that was
meant to stop them went to a wrapper). The check kills what it finds, so that one leak is
reported once, by the test that made it, and then fails that test.
"""

import os
import signal
import warnings
from pathlib import Path

import pytest


def processes_mentioning(text):
    """(pid, command line) of every live process but this one whose command line contains
    `text`. Exited children not yet reaped have an empty command line and do not count."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            cmd = (d / "cmdline").read_bytes()
        except OSError:  # gone meanwhile, or not ours to read
            continue
        if text.encode() in cmd:
            found.append((int(d.name), cmd.replace(b"\0", b" ").decode(errors="replace").strip()))
    return found


@pytest.fixture(autouse=True)
def no_process_outlives_its_test(tmp_path_factory):
    yield
    if not Path("/proc/self/cmdline").exists():
        # CI runs Linux; elsewhere there is no /proc to look in, and saying so beats a
        # check that silently passes.
        warnings.warn("no /proc: cannot check that the test stopped the processes it started")
        return
    # The separator keeps pytest-3 from matching pytest-30.
    base = str(tmp_path_factory.getbasetemp()) + os.sep
    left = processes_mentioning(base)
    for pid, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, "processes left running by this test (now killed):\n" + "\n".join(
        f"  {pid} {cmd}" for pid, cmd in left)
