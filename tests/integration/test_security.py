"""Nobody else joins a tcp run (docs/protocol.md, Security; issue 12).

`lbmlsm run --transport tcp` makes fresh CURVE keys for the run; the coupler admits on each
endpoint only the public key made for that participant. Each case starts a small solid-only
run on loopback with `--external solid`, so that the test controls who connects and when:

1. an intruder without keys (plain ZMTP) connects first and says a valid Hello: it gets no
   Welcome (nothing at all), the coupler logs the refusal, and the real solid started after it
   completes the run;
2. intruders with a wrong key likewise: one with its own key pair and the run's server public
   key (public by design: refused by the ZAP handler, which logs its address), one with a
   wrong server key (the coupler cannot decrypt its handshake);
3. only refused clients ever connect: the run fails after --connect-timeout, and the message
   names the refused connections (address and reason); a real solid_solver given another
   run's key is told that the coupler refused its key, and one given a key file other users
   can read refuses to use it;
4. the key files are mode 0600 in a 0700 directory, and that directory is removed with the
   run: every run here has its own TMPDIR, which must be empty afterwards;
5. an insecure run (--insecure) works and warns, and the coupler refuses a tcp endpoint
   without keys unless told --insecure.
(The Python client library in an encrypted run: test_python_participant.py, tcp case.)
"""
import os
import re
import shlex
import stat
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import zmq

from lbmlsm_testing import LAUNCHER, REPO, SCENARIOS, lbmlsm, removed_at_exit, scratch, summary

sys.path.insert(0, os.path.join(REPO, "clients", "python"))
from lbmlsm_client import coupling_pb2, envelope  # noqa: E402
from lbmlsm_client.curve import read_key_file  # noqa: E402

VACUO = f"{SCENARIOS}/breathing_vacuo.textproto"
SMALL = "steps: 40 shell { middle_radius: 8 thickness: 3 }"
BUILD = os.environ.get("LBMLSM_BUILD_DIR", os.path.join(REPO, "build"))


class ExternalRun:
    """`lbmlsm run VACUO --transport tcp --external solid` in its own TMPDIR; parses the
    printed command line of the solid (endpoint and key file)."""

    def __init__(self, name, connect_timeout, extra=()):
        self.out = scratch(name)
        self.tmpdir = removed_at_exit(tempfile.mkdtemp(prefix="lbmlsm-sec-"))
        env = dict(os.environ, TMPDIR=self.tmpdir)
        self.launcher = subprocess.Popen(
            [sys.executable, LAUNCHER, "run", VACUO, "--out", self.out, "--quiet", "--set", SMALL,
             "--external", "solid", "--transport", "tcp", "--host", "127.0.0.1",
             "--connect-timeout", str(connect_timeout)] + list(extra),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.lines = []
        self.command = None
        deadline = time.monotonic() + 60
        while self.command is None and time.monotonic() < deadline:
            line = self.launcher.stderr.readline()
            if not line:
                break
            self.lines.append(line)
            if "external solid: start it with: " in line:
                self.command = shlex.split(line.split("start it with: ", 1)[1])
        assert self.command is not None, "".join(self.lines)
        self.endpoint = self.command[self.command.index("--coupler") + 1]
        self.key_file = (self.command[self.command.index("--curve-keys") + 1]
                         if "--curve-keys" in self.command else None)
        self.rest = []
        self.drain = threading.Thread(target=lambda: self.rest.extend(self.launcher.stderr),
                                      daemon=True)
        self.drain.start()

    def coupler_log(self):
        with open(os.path.join(self.out, "logs", "coupler.log")) as f:
            return f.read()

    def wait_for_log(self, *texts, seconds=10):
        """Waits until the coupler's log holds one of `texts`."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if any(text in self.coupler_log() for text in texts):
                return True
            time.sleep(0.05)
        return False

    def finish(self, timeout=120):
        self.launcher.wait(timeout=timeout)
        self.drain.join(timeout=5)
        self.launcher.stdout.close()
        self.launcher.stderr.close()
        return self.launcher.returncode, "".join(self.lines + self.rest)


class Intruder:
    """A DEALER that connects to `endpoint` and says a valid solid Hello at once (queued by
    ZeroMQ until a handshake succeeds). keys = (server_public, public, secret) or None."""

    def __init__(self, endpoint, keys=None):
        self.context = zmq.Context()
        self.socket = self.context.socket(zmq.DEALER)
        self.socket.linger = 0
        if keys:
            self.socket.curve_serverkey, self.socket.curve_publickey, \
                self.socket.curve_secretkey = keys
        self.socket.connect(endpoint)
        hello = envelope(hello=coupling_pb2.Hello(
            role=coupling_pb2.ROLE_SOLID, protocol_version=coupling_pb2.PROTOCOL_VERSION_CURRENT,
            implementation="intruder 0", pid=os.getpid()))
        self.socket.send(hello.SerializeToString())

    def received_anything(self):
        return self.socket.poll(0) != 0

    def close(self):
        self.socket.close()
        self.context.term()


def run_solid(command, timeout=120):
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def write_key_file(path, text, mode=0o600):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, mode)  # whatever the umask


def other_keys(server_public):
    """A participant key file's text with a fresh pair (not the run's) and `server_public`."""
    public, secret = zmq.curve_keypair()
    return (f"server-public-key = {server_public.decode()}\npublic-key = {public.decode()}\n"
            f"secret-key = {secret.decode()}\n")


class SecurityTest(unittest.TestCase):
    def assert_completed_and_clean(self, run, intruders):
        # A real solid after the intruders: the run completes all its steps.
        solid = run_solid(run.command)
        code, stderr = run.finish()
        self.assertEqual(solid.returncode, 0, solid.stderr)
        self.assertEqual(code, 0, stderr)
        self.assertEqual(summary(run.out)["steps"], 40)
        self.assertEqual(summary(run.out)["processes"], ["solid_solver"])
        for intruder in intruders:
            self.assertFalse(intruder.received_anything(), "an intruder got a message")
            intruder.close()
        # The run directory with the key files went with the run: TMPDIR is empty.
        self.assertFalse(os.path.exists(run.key_file))
        self.assertEqual(os.listdir(run.tmpdir), [])

    def test_intruder_without_keys_is_refused(self):
        run = ExternalRun("sec-plain", connect_timeout=60)
        # The key files: 0600, in a 0700 directory of this run's TMPDIR.
        self.assertTrue(run.key_file.startswith(run.tmpdir + os.sep), run.key_file)
        directory = os.path.dirname(run.key_file)
        self.assertEqual(stat.S_IMODE(os.stat(directory).st_mode), 0o700)
        for name in sorted(os.listdir(directory)):
            self.assertEqual(stat.S_IMODE(os.stat(os.path.join(directory, name)).st_mode), 0o600,
                             name)
        self.assertEqual(sorted(os.listdir(directory)), ["coupler.key", "solid.key"])
        intruder = Intruder(run.endpoint)
        # Either end may notice the mechanism mismatch first (a race).
        self.assertTrue(run.wait_for_log("a client without CURVE",
                                         "a client that broke off the handshake"),
                        run.coupler_log())
        time.sleep(0.3)  # it would have had its Welcome by now: the coupler answers Hello at once
        self.assertFalse(intruder.received_anything())
        self.assert_completed_and_clean(run, [intruder])

    def test_intruders_with_wrong_keys_are_refused(self):
        run = ExternalRun("sec-wrong", connect_timeout=60)
        keys = read_key_file(run.key_file)
        server_public = keys["server-public-key"].encode()
        # Knows the server's public key (it is public by design) but has its own pair.
        public, secret = zmq.curve_keypair()
        zap_refused = Intruder(run.endpoint, (server_public, public, secret))
        # Has not even the server key.
        wrong_server, _ = zmq.curve_keypair()
        undecryptable = Intruder(run.endpoint, (wrong_server, public, secret))
        self.assertTrue(run.wait_for_log("from a client at 127.0.0.1: its CURVE public key is not "
                                         "the key this run made"), run.coupler_log())
        self.assertTrue(run.wait_for_log("could not be decrypted"), run.coupler_log())
        # Each refused client keeps retrying (every 100 ms): logged once each, not per attempt.
        time.sleep(0.5)
        log = run.coupler_log()
        self.assertEqual(log.count("its CURVE public key is not"), 1, log)
        self.assertEqual(log.count("could not be decrypted"), 1, log)
        self.assert_completed_and_clean(run, [zap_refused, undecryptable])

    def test_only_refused_clients_time_out_naming_them(self):
        run = ExternalRun("sec-timeout", connect_timeout=4)
        server_public = read_key_file(run.key_file)["server-public-key"].encode()
        plain = Intruder(run.endpoint)
        scratch_dir = removed_at_exit(tempfile.mkdtemp(prefix="lbmlsm-sec-keys-"))
        # Our own solid_solver with another run's key: told that its key was refused.
        wrong = os.path.join(scratch_dir, "wrong.key")
        write_key_file(wrong, other_keys(server_public))
        command = list(run.command)
        command[command.index("--curve-keys") + 1] = wrong
        refused = run_solid(command, timeout=60)
        self.assertEqual(refused.returncode, 1, refused.stderr)
        self.assertIn("refused this participant's CURVE key", refused.stderr)
        # A key file other users can read is not used at all.
        readable = os.path.join(scratch_dir, "readable.key")
        write_key_file(readable, other_keys(server_public), mode=0o644)
        command[command.index("--curve-keys") + 1] = readable
        unprotected = run_solid(command, timeout=60)
        self.assertEqual(unprotected.returncode, 1, unprotected.stderr)
        self.assertIn("is accessible to other users (mode 644)", unprotected.stderr)
        code, stderr = run.finish()
        plain.close()
        self.assertNotEqual(code, 0, stderr)
        error = summary(run.out)["error"]
        self.assertIn("solid_solver did not connect to tcp://127.0.0.1:", error)
        self.assertIn("(was it started?); refused instead: ", error)
        # The plain intruder: either end may notice the mechanism mismatch first (a race).
        self.assertRegex(error, r"(a client without CURVE \(plain ZMTP, no keys\): security mechanism "
                                r"mismatch|a client that broke off the handshake \(no CURVE, or not "
                                r"this run's keys\)) \(at [0-9:]+ UTC(, [0-9]+ attempts)?\)")
        self.assertRegex(error, r"a client at 127\.0\.0\.1: its CURVE public key is not the key "
                                r"this run made for the solid_solver endpoint \(at [0-9:]+ UTC")
        self.assertIn(error, stderr)  # the launcher prints the coupler's reason
        self.assertEqual(os.listdir(run.tmpdir), [])

    def test_insecure_run_warns_and_coupler_refuses_plain_tcp_without_it(self):
        out = scratch("sec-insecure")
        tmpdir = removed_at_exit(tempfile.mkdtemp(prefix="lbmlsm-sec-"))
        r = lbmlsm("run", VACUO, "--out", out, "--quiet", "--set", SMALL, "--transport", "tcp",
                   "--insecure", env=dict(os.environ, TMPDIR=tmpdir))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("warning: --insecure: the tcp connections are neither authenticated nor "
                      "encrypted", r.stderr)
        with open(os.path.join(out, "logs", "coupler.log")) as f:
            self.assertIn("is plain tcp (--insecure)", f.read())
        self.assertEqual(os.listdir(tmpdir), [])
        # The coupler itself, started by hand on tcp without keys, refuses to listen.
        c = subprocess.run([os.path.join(BUILD, "bin", "coupler"), "--scene", VACUO, "--out", out,
                            "--solid-endpoint", "tcp://127.0.0.1:0", "--connect-timeout", "1"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(c.returncode, 1, c.stderr)
        self.assertIn("without --curve-keys FILE: anyone who reaches the port could join", c.stderr)


if __name__ == "__main__":
    unittest.main()
