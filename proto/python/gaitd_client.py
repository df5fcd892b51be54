"""Python client for the gaitd socket protocol (proto/PROTOCOL.md). Standard library only.

    from gaitd_client import Client

    with Client() as gaitd:                      # resolves the default socket, reads VERSION
        gaitd.watch(["DISTANCE"], streams="shimmer3-*/accel_ln")
        for obj in gaitd:                        # every object the server sends
            if obj["class"] == "DISTANCE":
                print(obj["stream"], obj.get("distance"))

Commands (watch, devices, mark, calibrate, record_*, stats, ping) send one request with an "id"
and return its reply; an ERROR reply raises GaitdError. Asynchronous objects that arrive while a
command waits for its reply are kept and returned by iteration, in order, so nothing is lost.
"""

import collections
import itertools
import json
import os
import socket

PROTO_MAJOR = 1
MAX_LINE_BYTES = 64 * 1024  # including the newline, both directions (PROTOCOL.md "FRAMING")
SYSTEM_SOCKET = "/run/gaitd/gaitd.sock"

__all__ = ["Client", "GaitdError", "ConnectionClosed", "default_socket_path", "PROTO_MAJOR"]


class GaitdError(Exception):
    """An ERROR object in reply to a request."""

    def __init__(self, reply):
        self.reply = reply
        self.code = reply.get("code", "")
        self.message = reply.get("message", "")
        super().__init__("%s: %s" % (self.code, self.message))


class ConnectionClosed(Exception):
    """The server closed the connection."""


def default_socket_path(explicit=None, environ=None):
    """The socket path, resolved as PROTOCOL.md "FRAMING" says (explicit, $GAITD_SOCKET,
    $XDG_RUNTIME_DIR/gaitd/gaitd.sock if it exists, /run/gaitd/gaitd.sock)."""
    env = os.environ if environ is None else environ
    if explicit:
        return explicit
    if env.get("GAITD_SOCKET"):
        return env["GAITD_SOCKET"]
    runtime = env.get("XDG_RUNTIME_DIR")
    if runtime:
        user = os.path.join(runtime, "gaitd", "gaitd.sock")
        if os.path.exists(user):
            return user
    return SYSTEM_SOCKET


class Client:
    """One connection to gaitd."""

    def __init__(self, path=None, timeout=None):
        """Connects, reads the VERSION banner (self.version) and checks the protocol major.
        `timeout` (seconds) bounds every read; None waits forever."""
        self.path = default_socket_path(path)
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(timeout)
        try:
            self._sock.connect(self.path)
        except OSError as e:
            self._sock.close()
            raise ConnectionError("cannot connect to gaitd at %s: %s" % (self.path, e.strerror or e)) from e
        self._buffer = b""
        self._pending = collections.deque()
        self._ids = itertools.count(1)
        self.version = self._read_raw()
        if self.version.get("class") != "VERSION":
            self.close()
            raise ConnectionError("expected a VERSION banner, got %r" % (self.version,))
        if self.version.get("proto_major") != PROTO_MAJOR:
            self.close()
            raise ConnectionError("gaitd speaks protocol %s.x, this client %d.x"
                                  % (self.version.get("proto_major"), PROTO_MAJOR))

    # -- framing -----------------------------------------------------------------------------

    def send(self, obj):
        """Sends one request object as one line (no reply is read)."""
        line = json.dumps(obj, separators=(",", ":"), ensure_ascii=False).encode("utf-8") + b"\n"
        if len(line) > MAX_LINE_BYTES:
            raise ValueError("request of %d bytes exceeds the %d-byte line limit" % (len(line), MAX_LINE_BYTES))
        self._sock.sendall(line)

    def _read_raw(self):
        while True:
            newline = self._buffer.find(b"\n")
            if newline >= 0:
                line, self._buffer = self._buffer[:newline], self._buffer[newline + 1:]
                if not line.strip():
                    continue
                return json.loads(line.decode("utf-8"))
            if len(self._buffer) >= MAX_LINE_BYTES:
                raise ConnectionError("server line longer than %d bytes" % MAX_LINE_BYTES)
            chunk = self._sock.recv(65536)
            if not chunk:
                raise ConnectionClosed("gaitd closed the connection")
            self._buffer += chunk

    def read(self):
        """The next server object: kept asynchronous objects first, then from the socket."""
        if self._pending:
            return self._pending.popleft()
        return self._read_raw()

    def __iter__(self):
        """Every server object, until the connection closes."""
        while True:
            try:
                yield self.read()
            except ConnectionClosed:
                return

    # -- requests ----------------------------------------------------------------------------

    def request(self, cmd, **fields):
        """Sends {"cmd": cmd, **fields} with a fresh id and returns its reply. Fields set to None
        are left out. Raises GaitdError on ERROR."""
        request_id = next(self._ids)
        obj = {"cmd": cmd, "id": request_id}
        obj.update({k: v for k, v in fields.items() if v is not None})
        self.send(obj)
        while True:
            reply = self._read_raw()
            if reply.get("id") == request_id:
                if reply.get("class") == "ERROR":
                    raise GaitdError(reply)
                return reply
            self._pending.append(reply)

    def watch(self, classes=None, streams=None, profile=None, sample_decimation=None, enable=True):
        """Subscribes (replacing any previous watch) and returns the WATCH reply.
        `classes`: e.g. ["DISTANCE", "SEGMENT"]; `streams`: a glob or a list of globs."""
        return self.request("watch", enable=enable, classes=list(classes) if classes else None,
                            streams=streams, profile=profile, sample_decimation=sample_decimation)

    def unwatch(self):
        return self.request("watch", enable=False)

    def devices(self):
        """The DEVICES reply's list of DEVICE objects."""
        return self.request("devices")["devices"]

    def mark(self, label=None, streams=None):
        return self.request("mark", label=label, streams=streams)

    def calibrate(self, streams=None, ofi=False):
        return self.request("calibrate", streams=streams, ofi=ofi or None)

    def record_start(self, name=None):
        return self.request("record", action="start", name=name)

    def record_stop(self):
        return self.request("record", action="stop")

    def record_status(self):
        return self.request("record", action="status")

    def stats(self):
        return self.request("stats")

    def ping(self):
        return self.request("ping")

    # -- lifetime ----------------------------------------------------------------------------

    def close(self):
        self._sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
