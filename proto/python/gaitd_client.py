"""Python client for the gaitd socket protocol (proto/PROTOCOL.md). Standard library only at run time.

    pip install ./proto/python                   # or use the module from the tree

    import gaitd_client
    rows = gaitd_client.to_rows(gaitd_client.distances("/tmp/gaitd.sock", count=20))
    gaitd_client.write_csv(rows, "distances.csv")

`distances()` yields each segment's DISTANCE object as gaitd publishes it; `to_rows()` flattens them
into one dict per segment (SI units in the column names), `write_csv()` writes them, and
`to_dataframe()` makes a pandas DataFrame (pandas is imported only then; `pip install
./proto/python[pandas]`). For everything else, the Client:

    with gaitd_client.Client() as gaitd:         # resolves the default socket, reads VERSION
        gaitd.watch(["DISTANCE"], streams="shimmer3-*/accel_ln")
        for obj in gaitd:                        # every object the server sends
            if obj["class"] == "DISTANCE":
                print(obj["stream"], obj.get("distance"))

Commands (watch, devices, mark, calibrate, record_*, stats, ping) send one request with an "id"
and return its reply; an ERROR reply raises GaitdError. Asynchronous objects that arrive while a
command waits for its reply are kept and returned by iteration, in order, so nothing is lost.
"""

import collections
import csv
import itertools
import json
import os
import socket
import stat

PROTO_MAJOR = 1
MAX_LINE_BYTES = 64 * 1024  # including the newline, both directions (PROTOCOL.md "FRAMING")
SYSTEM_SOCKET = "/run/gaitd/gaitd.sock"

__version__ = "0.1.0"  # the gaitd release (CMakeLists.txt project VERSION); pyproject.toml reads it

# The estimators a DISTANCE may carry (PROTOCOL.md "DISTANCE", METHODS.md), in protocol order.
METHODS = ("cms", "lri", "lra", "msi", "ofi", "ddi")

__all__ = ["Client", "GaitdError", "ConnectionClosed", "default_socket_path", "distances", "to_rows", "row_fields",
           "write_csv", "to_dataframe", "METHODS", "PROTO_MAJOR"]


class GaitdError(Exception):
    """An ERROR object in reply to a request."""

    def __init__(self, reply):
        self.reply = reply
        self.code = reply.get("code", "")
        self.message = reply.get("message", "")
        super().__init__("%s: %s" % (self.code, self.message))


class ConnectionClosed(Exception):
    """The server closed the connection."""


def default_socket_path(explicit=None, environ=None, uid=None):
    """The socket path, resolved as PROTOCOL.md "FRAMING" says: explicit, $GAITD_SOCKET, the first of
    $XDG_RUNTIME_DIR/gaitd/gaitd.sock and /tmp/gaitd-UID/gaitd.sock that is a socket (a user's gaitd),
    /run/gaitd/gaitd.sock. `environ` and `uid` default to the process's."""
    env = os.environ if environ is None else environ
    if explicit:
        return explicit
    if env.get("GAITD_SOCKET"):
        return env["GAITD_SOCKET"]
    candidates = []
    if env.get("XDG_RUNTIME_DIR"):
        candidates.append(os.path.join(env["XDG_RUNTIME_DIR"], "gaitd", "gaitd.sock"))
    candidates.append("/tmp/gaitd-%d/gaitd.sock" % (os.getuid() if uid is None else uid))
    for path in candidates:
        try:
            if stat.S_ISSOCK(os.stat(path).st_mode):  # a file that is not a socket is no daemon
                return path
        except OSError:
            pass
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

    def distances(self, streams=None, count=None):
        """Watches DISTANCE (on `streams`, a glob or a list of globs; default every stream) and yields
        each DISTANCE object as segments end: `count` of them, or until gaitd closes the connection.
        Other objects (OVERFLOW, ERROR) are skipped."""
        self.watch(["DISTANCE"], streams=streams)
        seen = 0
        if count is not None and count <= 0:
            return
        for obj in self:
            if obj.get("class") != "DISTANCE":
                continue
            yield obj
            seen += 1
            if count is not None and seen >= count:
                return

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


# -- distances as rows ----------------------------------------------------------------------------

def distances(path=None, streams=None, count=None, timeout=None):
    """Connects to gaitd (`path` resolved as default_socket_path does) and yields DISTANCE objects
    as segments end: `count` of them, or until gaitd stops. `timeout` (seconds) bounds each read."""
    with Client(path, timeout=timeout) as client:
        yield from client.distances(streams=streams, count=count)


def row_fields(methods=METHODS):
    """The columns of to_rows(): the segment, the primary distance and noise, quality, then one
    distance column per method (m along the axis; empty where the method was not computed)."""
    return (["stream", "segment", "t_start_s", "t_end_s", "duration_s", "samples", "axis", "primary",
             "distance_m", "noise_m", "valid", "flags"] + ["%s_m" % m for m in methods])


def to_rows(objects, methods=METHODS):
    """One flat dict per DISTANCE object (others are skipped), keys as row_fields(methods): numbers
    as numbers, `flags` joined with ';', None where the object has no value."""
    rows = []
    for obj in objects:
        if obj.get("class") != "DISTANCE":
            continue
        estimates = obj.get("estimates") or {}
        primary = obj.get("primary")
        quality = obj.get("quality") or {}
        row = {
            "stream": obj.get("stream"), "segment": obj.get("segment"), "t_start_s": obj.get("t_start"),
            "t_end_s": obj.get("t_end"), "duration_s": obj.get("duration"), "samples": obj.get("samples"),
            "axis": obj.get("axis"), "primary": primary, "distance_m": obj.get("distance"),
            "noise_m": (estimates.get(primary) or {}).get("noise"), "valid": quality.get("valid"),
            "flags": ";".join(quality.get("flags") or []),
        }
        for m in methods:
            row["%s_m" % m] = (estimates.get(m) or {}).get("distance")
        rows.append(row)
    return rows


def write_csv(rows, file, methods=METHODS):
    """Writes rows (from to_rows, or DISTANCE objects, flattened on the way) as CSV with a header to
    `file` (a path or an open text file); returns the number of rows. Missing values are empty."""
    rows = list(rows)
    if rows and "class" in rows[0]:
        rows = to_rows(rows, methods)
    close = isinstance(file, (str, bytes, os.PathLike))
    f = open(file, "w", newline="", encoding="utf-8") if close else file
    try:
        writer = csv.DictWriter(f, fieldnames=row_fields(methods), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    finally:
        if close:
            f.close()
    return len(rows)


def to_dataframe(objects, methods=METHODS):
    """A pandas DataFrame of to_rows(objects): one row per segment, the columns of row_fields().
    pandas is imported here only (the module itself needs the standard library alone)."""
    try:
        import pandas  # noqa: PLC0415 - optional, imported on use
    except ImportError as e:
        raise ImportError("to_dataframe needs pandas (pip install pandas, or ./proto/python[pandas])") from e
    return pandas.DataFrame(to_rows(objects, methods), columns=row_fields(methods))
