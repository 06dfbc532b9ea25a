"""Ctrl-C at any moment, the energy's C++ compilation included, is exit 130 with nothing written."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from growshell.fem.model.interrupts import watch_interrupts
from growshell.references import WIDER_CYLINDER_CASE

# A process started in the background without job control (``cmd &`` in a script) ignores
# SIGINT, its children too, and a non-interactive sh cannot trap a signal ignored on entry:
# there Ctrl-C reaches nothing and the watch has nothing to see.
pytestmark = pytest.mark.skipif(signal.getsignal(signal.SIGINT) is signal.SIG_IGN,
                                reason="SIGINT is ignored in this process (started in the background)")

CASE = WIDER_CYLINDER_CASE + """\
[simulation]
elements = [2, 1, 1]
order = 2
"""

# a stand-in for NGSolve's compiler wrapper: says it started, then compiles for a long time
SLOW_COMPILER = """#!/bin/sh
touch "{started}"
sleep 60
"""


def test_the_watch_turns_a_sigint_to_the_group_into_keyboard_interrupt():
    with pytest.raises(KeyboardInterrupt):
        with watch_interrupts() as watch:
            os.kill(watch._process.pid, signal.SIGINT)  # what Ctrl-C sends the whole group
            time.sleep(0.5)
            raise RuntimeError("problem calling compiler")  # NGSolve's report of its killed child
    with watch_interrupts() as watch:  # no Ctrl-C: the body's result stands
        pass
    assert not watch.interrupted


@pytest.mark.needs_ngsolve
def test_ctrl_c_during_the_compilation_of_the_energy(tmp_path):
    """Once, SIGINT killed only the compiler; the run fell back to the interpreted form and exited 0."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    started = tmp_path / "compiler-started"
    (bindir / "ngscxx").write_text(SLOW_COMPILER.format(started=started))
    (bindir / "ngscxx").chmod(0o755)
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    out = tmp_path / "runs" / "fem"
    env = {**os.environ, "PATH": f"{bindir}{os.pathsep}{os.path.dirname(sys.executable)}{os.pathsep}"
                                 f"{os.environ.get('PATH', '')}"}
    proc = subprocess.Popen([sys.executable, "-m", "growshell", "simulate", str(case), "--out", str(out),
                             "--grid", "9", "9", "--no-progress"], env=env, cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not started.exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C on a terminal: the whole foreground group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "growshell: interrupted; no output written"
    assert "using the interpreted form" not in err
    assert not out.exists()
    assert not out.parent.exists() or not list(out.parent.iterdir())  # no temporary sibling either
