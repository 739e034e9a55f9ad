"""The Python prescribed solid (clients/python/prescribed_solid.py) against the C++ one.

1. Exchanged arrays: both solids are driven by the same scripted requests (the conformance
   suite's coupler) for every motion kind; their Ready (interface node ids, reference/initial
   positions, velocities, mass) and every SolidState (positions, velocities, observables) must
   be identical bit for bit. The formulas are the same, and prescribed_solid is compiled without
   floating-point contraction (solid_solver/CMakeLists.txt) because a fused multiply-add in
   s = 1 + a sin(w t) alone made 1 step in 150 differ by one rounding.
2. Coupled with the real fluid_solver through the launcher (`--solid-command`): every recorded
   observable of the fluid (forces on the solid, mass, momentum, created/destroyed nodes) and
   of the solid equals the run with the C++ prescribed_solid bit for bit: the fluid is
   deterministic, so equal inputs give equal forces.
3. tcp on loopback with `--external fluid`: the launcher starts the coupler (bound on
   127.0.0.1) and the Python solid, prints the fluid's command line, the test starts it; the
   run, encrypted with CURVE (both participants get --curve-keys), completes and matches the
   ipc run.
"""
import os
import shlex
import subprocess
import sys
import threading
import time
import unittest

import numpy as np

from lbmlsm_testing import (LAUNCHER, REPO, SCENARIOS, lbmlsm, observables, scratch,
                            socket_directory, summary)

sys.path.insert(0, os.path.join(REPO, "clients", "python"))
from lbmlsm_client import conformance, load_scene  # noqa: E402

PYTHON_SOLID = f"{sys.executable} {REPO}/clients/python/prescribed_solid.py"
BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))
SCENE = f"{SCENARIOS}/prescribed_oscillation.textproto"
SMALL = "steps: 120 shell { middle_radius: 8 thickness: 3 }"
MOTIONS = {
    "oscillation": "",
    "translation": "shell { prescribed { kind: TRANSLATION velocity { x: 0.01 y: -0.003 z: 0.002 } } }",
    "rest": "shell { center { x: 0.25 y: -0.5 z: 0.125 } prescribed { kind: REST } }",
}


def drive(command, scenario, steps):
    """Ready and the SolidStates of `steps` requests (zero forces, observables wanted)."""
    ctx = conformance.Context(conformance.ROLE_SOLID, scenario)
    session = conformance.Session(command, conformance.ROLE_SOLID, socket_directory(), "solid")
    try:
        ready, _, interface = conformance.set_up(session, ctx)
        states = [conformance.step(session, ctx, interface, k) for k in range(1, steps + 1)]
    finally:
        session.close()
    return ready, states


class ExchangedArrays(unittest.TestCase):
    def test_python_and_cpp_solids_send_identical_arrays(self):
        for motion, fragment in MOTIONS.items():
            with self.subTest(motion=motion):
                scenario = load_scene(SCENE, [SMALL, fragment])
                cpp = drive([os.path.join(BUILD, "bin", "prescribed_solid")], scenario, 150)
                py = drive(shlex.split(PYTHON_SOLID), scenario, 150)
                self.assertGreater(len(cpp[0].interface.node_ids), 0)
                self.assertEqual(cpp[0].interface.SerializeToString(),
                                 py[0].interface.SerializeToString())
                self.assertEqual(cpp[0].solid_observables, py[0].solid_observables)
                for a, b in zip(cpp[1], py[1]):
                    self.assertEqual(list(a.positions), list(b.positions), f"step {a.step}")
                    self.assertEqual(list(a.velocities), list(b.velocities), f"step {a.step}")
                    self.assertEqual(a.observables, b.observables, f"step {a.step}")


def assert_same_observables(test, a, b):
    test.assertEqual(sorted(a), sorted(b))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


class CoupledWithFluid(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cpp_out, cls.py_out = scratch("pysolid-cpp"), scratch("pysolid-py")
        cls.cpp = lbmlsm("run", SCENE, "--out", cls.cpp_out, "--quiet", "--set", SMALL)
        cls.py = lbmlsm("run", SCENE, "--out", cls.py_out, "--quiet", "--set", SMALL,
                        "--solid-command", PYTHON_SOLID)

    def test_both_runs_complete(self):
        self.assertEqual(self.cpp.returncode, 0, self.cpp.stderr)
        self.assertEqual(self.py.returncode, 0, self.py.stderr)
        self.assertEqual(summary(self.py_out)["processes"], ["prescribed_solid_py", "fluid_solver"])

    def test_fluid_forces_and_observables_match_bit_for_bit(self):
        a, b = observables(self.cpp_out), observables(self.py_out)
        self.assertGreater(int(np.sum(a["created_nodes"])), 0)  # the wall really moves
        assert_same_observables(self, a, b)

    def test_tcp_external_fluid_on_loopback(self):
        out = scratch("pysolid-tcp")
        launcher = subprocess.Popen(
            [sys.executable, LAUNCHER, "run", SCENE, "--out", out, "--quiet", "--set", SMALL,
             "--solid-command", PYTHON_SOLID, "--external", "fluid", "--transport", "tcp",
             "--host", "127.0.0.1", "--connect-timeout", "60"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # The launcher prints the fluid's command line, then waits for the run to end.
        lines, command = [], None
        deadline = time.monotonic() + 60
        while command is None and time.monotonic() < deadline:
            line = launcher.stderr.readline()
            if not line:
                break
            lines.append(line)
            if "external fluid: start it with: " in line:
                command = line.split("start it with: ", 1)[1].strip()
        self.assertIsNotNone(command, "".join(lines))
        self.assertIn("--coupler tcp://127.0.0.1:", command)
        # Encrypted (docs/protocol.md, Security): the Python solid and the fluid got key files.
        self.assertIn(" --curve-keys ", command)
        rest = []
        drain = threading.Thread(target=lambda: rest.extend(launcher.stderr), daemon=True)
        drain.start()
        fluid = subprocess.run(shlex.split(command), capture_output=True, text=True, timeout=300)
        launcher.wait(timeout=120)
        drain.join(timeout=5)
        launcher.stdout.close()
        launcher.stderr.close()
        self.assertEqual(fluid.returncode, 0, fluid.stderr)
        self.assertEqual(launcher.returncode, 0, "".join(lines + rest))
        with open(os.path.join(out, "logs", "external_fluid.command")) as f:
            self.assertEqual(f.read().strip(), command)
        self.assertEqual(summary(out)["processes"], ["prescribed_solid_py", "fluid_solver"])
        with open(os.path.join(out, "logs", "solid_command.log")) as f:
            solid_log = f.read()
        self.assertIn("--curve-keys", solid_log)  # the command line the log starts with
        self.assertNotIn("without --curve-keys", solid_log)
        assert_same_observables(self, observables(self.py_out), observables(out))


if __name__ == "__main__":
    unittest.main()
