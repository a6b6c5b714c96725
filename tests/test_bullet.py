"""course_lib.envs.bullet: pybullet's C-level start-up lines never reach the process's stdout or stderr."""

import subprocess
import sys

import pytest

pytest.importorskip("pybullet")

SCRIPT = """
from course_lib.envs.bullet import quiet_client
from course_lib.envs.humanoid.sim import HumanoidSim
clients = [quiet_client() for _ in range(3)]
sim = HumanoidSim()
sim.reset(seed=0)
sim.step((0.3, 0.0, 0.0))
sim.close()
for c in clients:
    c.disconnect()
print("done")
"""


def test_new_clients_print_nothing_when_stdout_is_a_pipe():
    """Piped output is block-buffered by C: the test catches a line that is buffered now and written later."""
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout == "done\n"
    assert "argv[0]" not in out.stderr and "build time" not in out.stderr
