"""CURVE keys of a tcp run (docs/protocol.md, Security), as proto/src/curve_auth.cpp reads them.

`scripts/lbmlsm run --transport tcp` makes fresh keys for every run and hands each participant
a key file (`--curve-keys FILE`, mode 0600):

    # comment lines start with '#' (Z85 itself has '#' and '=')
    server-public-key = <40 Z85 characters>   (the coupler's, which is the CURVE server)
    public-key = <40 Z85 characters>          (this participant's pair; the coupler admits
    secret-key = <40 Z85 characters>           only this public key on this endpoint)

    read_key_file(path) -> {name: key}   KeyFileError for a file other users can access, a bad
                                         line or key
    participant_keys(path) -> (server_public, public, secret), bytes
    apply_participant_keys(socket, path)      sets ZMQ_CURVE_SERVERKEY/PUBLICKEY/SECRETKEY
"""
import os
import stat

import zmq
import zmq.utils.z85



class KeyFileError(ValueError):
    """A missing, unprotected or malformed key file (a user-facing message)."""

Z85_KEY_LENGTH = 40  # Z85 text of a 32-byte key


def read_key_file(path):
    """The `name = key` pairs of a key file; checked as curve_auth.cpp checks them."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as e:
        raise KeyFileError(f"cannot open CURVE key file {path}: {e.strerror}") from None
    with os.fdopen(fd) as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"CURVE key file {path} is not a regular file")
        if st.st_mode & 0o077:
            raise KeyFileError(f"CURVE key file {path} is accessible to other users (mode "
                                   f"{st.st_mode & 0o777:o}): it holds a secret key; chmod 600 it")
        if st.st_uid != os.geteuid():
            raise KeyFileError(f"CURVE key file {path} belongs to another user (uid {st.st_uid})")
        text = f.read()
    keys = {}
    for number, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):  # whole-line comments only: Z85 has '#' and '='
            continue
        if "=" not in line:
            raise KeyFileError(f"{path}:{number}: expected 'name = key', got '{line}'")
        name, key = (part.strip() for part in line.split("=", 1))
        try:
            valid = len(key) == Z85_KEY_LENGTH and len(zmq.utils.z85.decode(key)) == 32
        except (ValueError, KeyError, IndexError):
            valid = False
        if not valid:
            raise KeyFileError(f"{path}:{number}: {name} is not a Z85-encoded 32-byte CURVE "
                                   f"key ({Z85_KEY_LENGTH} characters)")
        if name in keys:
            raise KeyFileError(f"{path}:{number}: {name} given twice")
        keys[name] = key
    return keys


def participant_keys(path):
    keys = read_key_file(path)
    missing = [n for n in ("server-public-key", "public-key", "secret-key") if n not in keys]
    if missing:
        raise KeyFileError(f"CURVE key file {path} has no {', '.join(missing)}")
    return (keys["server-public-key"].encode(), keys["public-key"].encode(),
            keys["secret-key"].encode())


def apply_participant_keys(socket, path):
    """Makes `socket` (before connect) a CURVE client with the keys of `path`."""
    if not zmq.has("curve"):
        raise KeyFileError(f"this libzmq ({zmq.zmq_version()}) has no CURVE "
                               "(zmq.has('curve') is false): it cannot join an encrypted tcp run")
    server_public, public, secret = participant_keys(path)
    socket.curve_serverkey = server_public
    socket.curve_publickey = public
    socket.curve_secretkey = secret
