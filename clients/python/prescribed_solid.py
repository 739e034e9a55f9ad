#!/usr/bin/python3
"""prescribed_solid_py: a solid participant whose shell moves by a prescribed rigid law.

The Python twin of the C++ prescribed_solid (solid_solver/app/prescribed_solid.cpp), and the
template for writing a participant of your own: copy this file, keep the three methods
check / setup / step, and replace the motion by your solver. lbmlsm_client does the protocol
(docs/protocol.md): connection and heartbeats, Hello/Welcome, Setup/Ready, step numbers,
array sizes, non-finite inputs, Error, Shutdown/Goodbye, exit codes and the command line.

Motion (proto/scenario.proto, PrescribedMotion): x_i(t) = C + s(t) (X_i - C) + d(t),
v_i = ds/dt (X_i - C) + dd/dt, with t = the step number (Δt = 1):
    REST                s = 1, d = 0
    TRANSLATION         s = 1, d = velocity t
    RADIAL_OSCILLATION  s = 1 + amplitude sin(angular_frequency t), d = 0
Nodes: the lattice sites b <= |X - C| < a of the shell; the interface is the nodes within
b + D + 2 of the centre (lbmlsm_client.shell), so node ids and array order equal the C++ ones.
The fluid forces are accepted and ignored: the motion is prescribed.

Usage (normally through the launcher):
    scripts/lbmlsm run scenarios/prescribed_oscillation.textproto --out DIR \\
        --solid-command "/usr/bin/python3 clients/python/prescribed_solid.py"
    clients/python/prescribed_solid.py --check SCENE [--set FRAGMENT]...
    clients/python/prescribed_solid.py --coupler ENDPOINT [--connect-timeout SECONDS]
"""
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # lbmlsm_client next to us

from lbmlsm_client import ROLE_SOLID, ParticipantError, coupling_pb2, main, scenario_pb2  # noqa: E402
from lbmlsm_client.shell import interface_node_ids, spherical_shell_sites  # noqa: E402

Motion = scenario_pb2.PrescribedMotion


class PrescribedShell:
    """The shell's nodes and the motion law, built from a Scenario (checked like the C++)."""

    def __init__(self, scenario, fluid_present):
        shell = scenario.shell
        if shell.model != scenario_pb2.PRESCRIBED:
            raise ParticipantError(f"shell.model = {scenario_pb2.SolidModel.Name(shell.model)}: "
                                   "prescribed_solid_py only moves PRESCRIBED shells")
        m = shell.prescribed
        if m.kind == Motion.RADIAL_OSCILLATION:
            if not abs(m.amplitude) < 0.5:
                raise ParticipantError(f"shell.prescribed.amplitude = {m.amplitude:g} must lie "
                                       "in (-0.5, 0.5)")
            if not math.isfinite(m.angular_frequency):
                raise ParticipantError("shell.prescribed.angular_frequency must be finite")
        self.motion_law = m
        self.kind_name = Motion.Kind.Name(m.kind)
        self.center = np.array([shell.center.x, shell.center.y, shell.center.z])
        self.mass = shell.density  # M = ρ_s Δx³
        sites = spherical_shell_sites(shell.middle_radius, shell.thickness)
        # X_i = C + offset, computed as in C++ so that X_i − C rounds identically.
        self.reference = self.center + sites.astype(np.float64)
        self.interface = (interface_node_ids(sites, shell.middle_radius, shell.thickness,
                                             scenario.coupling.cutoff)
                          if fluid_present else np.zeros(0, dtype=np.int64))

    def motion(self, t):
        """s, ds/dt, d, dd/dt at time t."""
        m = self.motion_law
        s, ds, d, dd = 1.0, 0.0, np.zeros(3), np.zeros(3)
        if m.kind == Motion.TRANSLATION:
            dd = np.array([m.velocity.x, m.velocity.y, m.velocity.z])
            d = dd * t
        elif m.kind == Motion.RADIAL_OSCILLATION:
            s = 1 + m.amplitude * math.sin(m.angular_frequency * t)
            ds = m.amplitude * m.angular_frequency * math.cos(m.angular_frequency * t)
        return s, ds, d, dd

    def state(self, t, nodes=None):
        """Positions and velocities (k, 3) of `nodes` (default all) at time t."""
        s, ds, d, dd = self.motion(t)
        X = self.reference if nodes is None else self.reference[nodes]
        return (self.center + s * (X - self.center)) + d, ds * (X - self.center) + dd

    def observables(self, t):
        """SolidObservables; sums run sequentially in node order, as the C++ loops do."""
        x, v = self.state(t)
        n = len(x)
        com = np.cumsum(x, axis=0)[-1] / n
        mean_v = np.cumsum(v, axis=0)[-1] / n
        speed2 = (v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]) + v[:, 2] * v[:, 2]
        kinetic = np.cumsum(0.5 * self.mass * speed2)[-1]
        r = x - com
        R = self.reference - self.center
        radial = np.cumsum(np.sqrt((r[:, 0] * r[:, 0] + r[:, 1] * r[:, 1]) + r[:, 2] * r[:, 2])
                           - np.sqrt((R[:, 0] * R[:, 0] + R[:, 1] * R[:, 1]) + R[:, 2] * R[:, 2]))[-1]
        return coupling_pb2.SolidObservables(
            mean_radial_displacement=radial / n,
            mean_velocity=scenario_pb2.Vec3(x=mean_v[0], y=mean_v[1], z=mean_v[2]),
            center_of_mass=scenario_pb2.Vec3(x=com[0], y=com[1], z=com[2]),
            kinetic_energy=kinetic, elastic_energy=0.0)

    def plan(self):
        description = f"prescribed shell ({self.kind_name}), Python: {len(self.reference)} nodes"
        if len(self.interface):
            description += f", {len(self.interface)} interface nodes"
        return coupling_pb2.SolverPlan(
            node_count=len(self.reference), active_node_count=len(self.reference), substeps=1,
            time_step=1.0, memory_bytes=self.reference.nbytes, description=description)


class PrescribedSolid:
    """A solid participant that moves the shell's nodes by a prescribed rigid law
(shell { model: PRESCRIBED prescribed { kind: REST|TRANSLATION|RADIAL_OSCILLATION } }),
written in Python on lbmlsm_client. Normally started by `scripts/lbmlsm run ... --solid-command`."""

    name = "prescribed_solid_py"
    version = "0.1.0"
    role = ROLE_SOLID
    # Only the prescribed motion: no wall, initial strain or velocity, no "checkpoint" (the
    # state is a function of t). The coupler refuses scenes that need more.
    capabilities = ["prescribed_motion"]

    def __init__(self, args):
        self.shell = None

    def check(self, scenario):
        """--check: build the node set and report what a run would do."""
        start = time.perf_counter()
        shell = PrescribedShell(scenario, scenario.HasField("fluid"))
        plan = shell.plan()
        return {"process": self.name, "node_count": plan.node_count,
                "interface_nodes": len(shell.interface), "substeps": 1,
                "memory_bytes": plan.memory_bytes,
                "build_seconds": time.perf_counter() - start, "description": plan.description}

    def setup(self, setup):
        """Setup -> Ready: the interface node set, the plan and the observables at t = 0."""
        self.shell = PrescribedShell(setup.scenario, setup.fluid_present)
        ids = self.shell.interface
        x0, v0 = self.shell.state(0.0, ids)
        interface = coupling_pb2.InterfaceNodes(
            node_ids=ids.tolist(), reference_positions=self.shell.reference[ids].ravel().tolist(),
            node_mass=self.shell.mass, initial_positions=x0.ravel().tolist(),
            initial_velocities=v0.ravel().tolist())
        return coupling_pb2.Ready(interface=interface, plan=self.shell.plan(),
                                  solid_observables=self.shell.observables(0.0))

    def step(self, request):
        """SolidStep -> SolidState at t = step (the library has checked step and arrays)."""
        t = float(request.step)
        state = coupling_pb2.SolidState()
        if len(self.shell.interface):
            x, v = self.shell.state(t, self.shell.interface)
            state.positions.extend(x.ravel().tolist())
            state.velocities.extend(v.ravel().tolist())
        if request.want_observables:
            state.observables.CopyFrom(self.shell.observables(t))
        return state


if __name__ == "__main__":
    sys.exit(main(PrescribedSolid))
