"""The lbmlsm coupling protocol for Python: the generated messages and the shared constants.

Interface:
    coupling_pb2, scenario_pb2   the modules protoc generated from proto/coupling.proto and
                                 proto/scenario.proto at build time (<build>/python)
    PROTOCOL_VERSION             the version this library speaks (coupling_pb2.PROTOCOL_VERSION_CURRENT)
    ROLE_SOLID, ROLE_FLUID       coupling_pb2.Role values
    ExitCode                     the exit codes every lbmlsm participant uses (participant.hpp)
    envelope(**body) -> Envelope one message, e.g. envelope(hello=coupling_pb2.Hello(...))
    body_name(Envelope) -> str   the name of the message an envelope carries ("solid_step", ...)
    python_module_directory()    where the generated modules were found

The generated modules are looked up, in this order, in $LBMLSM_PYTHON_PATH, in
$LBMLSM_BUILD_DIR/python, and in <repo>/build/python. They are build products (CMake target
lbmlsm_python_proto runs `protoc --python_out`), never copied into the source tree, so a Python
participant always speaks exactly the schema the C++ processes were built from.
"""
import enum
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_REPO = os.path.dirname(os.path.dirname(os.path.dirname(_HERE)))


def _candidate_directories():
    if os.environ.get("LBMLSM_PYTHON_PATH"):
        yield os.environ["LBMLSM_PYTHON_PATH"]
    if os.environ.get("LBMLSM_BUILD_DIR"):
        yield os.path.join(os.environ["LBMLSM_BUILD_DIR"], "python")
    yield os.path.join(_REPO, "build", "python")


def _find_generated():
    tried = []
    for directory in _candidate_directories():
        tried.append(directory)
        if os.path.exists(os.path.join(directory, "coupling_pb2.py")):
            return directory
    raise ImportError("lbmlsm: the generated protocol modules (coupling_pb2.py, scenario_pb2.py) "
                      f"were not found in {', '.join(tried)}: build first (./test.sh or cmake "
                      "--build BUILD), or set LBMLSM_BUILD_DIR / LBMLSM_PYTHON_PATH")


_GENERATED = _find_generated()
if _GENERATED not in sys.path:
    sys.path.insert(0, _GENERATED)

import coupling_pb2  # noqa: E402  (generated; imports scenario_pb2 as a top-level module)
import scenario_pb2  # noqa: E402

PROTOCOL_VERSION = coupling_pb2.PROTOCOL_VERSION_CURRENT
ROLE_SOLID = coupling_pb2.ROLE_SOLID
ROLE_FLUID = coupling_pb2.ROLE_FLUID


class ExitCode(enum.IntEnum):
    """Exit codes shared by every lbmlsm executable (proto/include/lbmlsm/common/participant.hpp)."""
    SUCCESS = 0
    ERROR = 1        # the run failed: bad input, refused physics, protocol violation
    USAGE = 2        # bad command line
    PEER_GONE = 3    # the coupler went away
    INTERRUPTED = 130  # SIGINT / SIGTERM


def envelope(**body):
    """An Envelope carrying one message: envelope(solid_state=SolidState(step=3))."""
    (name, message), = body.items()
    e = coupling_pb2.Envelope()
    getattr(e, name).CopyFrom(message)
    return e


def body_name(message):
    """The name of the message inside an Envelope, as in docs/protocol.md."""
    return message.WhichOneof("body") or "(empty envelope)"


def role_name(role):
    return coupling_pb2.Role.Name(role)


def python_module_directory():
    return _GENERATED
