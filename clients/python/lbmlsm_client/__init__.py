"""lbmlsm_client: write an lbmlsm coupling participant in Python (docs/protocol.md).

    from lbmlsm_client import ROLE_SOLID, coupling_pb2, main

Modules: protocol (generated messages, constants, exit codes), participant (the protocol loop
and the command-line contract), scene (text-format scenes), shell (the spherical shell lattice
and the interface-node rule our solids use), conformance (the scripted coupler behind
`scripts/lbmlsm conformance`). clients/python/prescribed_solid.py is the worked example.
"""
from .participant import (Channel, CouplerError, Participant, ParticipantError, PeerGone,
                          PeerTimeout, ProtocolError, check_finite, main, run_participant)
from .protocol import (PROTOCOL_VERSION, ROLE_FLUID, ROLE_SOLID, ExitCode, coupling_pb2,
                       envelope, scenario_pb2)
from .scene import SceneError, load_scene, parse_scene

__all__ = ["Channel", "CouplerError", "ExitCode", "PROTOCOL_VERSION", "Participant",
           "ParticipantError", "PeerGone", "PeerTimeout", "ProtocolError", "ROLE_FLUID",
           "ROLE_SOLID", "SceneError", "check_finite", "coupling_pb2", "envelope", "load_scene",
           "main", "parse_scene", "run_participant", "scenario_pb2"]
