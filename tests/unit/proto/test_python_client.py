#!/usr/bin/env python3
"""proto/python: the client module, the example and the transcript runner against a tiny in-test
server on a real Unix socket (the daemon's system tests run them against the real gaitd)."""

import ast
import csv
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import unittest

ROOT = os.environ.get("GAITD_SOURCE_DIR") or os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
PYDIR = os.path.join(ROOT, "proto", "python")
sys.path.insert(0, PYDIR)

import gaitd_client  # noqa: E402
import gaitd_transcript  # noqa: E402

DISTANCE = {"class": "DISTANCE", "stream": "mti-1/acc", "segment": 1, "t_start": 1.0, "t_end": 2.7,
            "duration": 1.7, "samples": 171, "axis": "z",
            "estimates": {"msi": {"distance": 0.0503, "vector": [0, 0, 0.0503], "noise": 0.0012}},
            "primary": "msi", "distance": 0.0503, "quality": {"valid": True, "flags": []}}


class TinyServer:
    """Speaks just enough of PROTOCOL.md to exercise a client: VERSION, ping, watch (with an
    asynchronous DISTANCE before and after the reply), devices, mark, ERROR, too_long."""

    def __init__(self, directory, major=1, distances_after_watch=3):
        self.path = os.path.join(directory, "gaitd.sock")
        self.major = major
        self.distances_after_watch = distances_after_watch
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(self.path)
        self.listener.listen(8)
        self.threads = []
        self.accepting = threading.Thread(target=self._accept, daemon=True)
        self.accepting.start()

    def _accept(self):
        while True:
            try:
                conn, _ = self.listener.accept()
            except OSError:
                return
            t = threading.Thread(target=self._serve, args=(conn,), daemon=True)
            t.start()
            self.threads.append(t)

    @staticmethod
    def _send(conn, obj):
        conn.sendall(json.dumps(obj, separators=(",", ":")).encode() + b"\n")

    def _serve(self, conn):
        with conn:
            self._send(conn, {"class": "VERSION", "release": "test", "proto_major": self.major, "proto_minor": 4})
            buffer = b""
            while True:
                chunk = conn.recv(65536)
                if not chunk:
                    return
                buffer += chunk
                while b"\n" in buffer:
                    line, buffer = buffer.split(b"\n", 1)
                    if len(line) + 1 > gaitd_client.MAX_LINE_BYTES:
                        self._send(conn, {"class": "ERROR", "code": "too_long", "message": "line too long"})
                        return
                    if line.strip() and not self._handle(conn, line):
                        return
                if len(buffer) >= gaitd_client.MAX_LINE_BYTES:
                    self._send(conn, {"class": "ERROR", "code": "too_long", "message": "line too long"})
                    return

    def _handle(self, conn, line):
        try:
            req = json.loads(line)
        except ValueError:
            self._send(conn, {"class": "ERROR", "code": "bad_json", "message": "not JSON"})
            return True
        ident = {"id": req["id"]} if "id" in req else {}
        cmd = req.get("cmd")
        if cmd == "ping":
            self._send(conn, dict({"class": "PONG"}, **ident))
        elif cmd == "watch":
            self._send(conn, dict(DISTANCE, segment=1))  # asynchronous, before the reply
            self._send(conn, dict({"class": "WATCH"}, **ident, enable=req.get("enable", True),
                                  classes=req.get("classes", ["DISTANCE"]), streams=["*"]))
            for n in range(2, 2 + self.distances_after_watch):
                self._send(conn, dict(DISTANCE, segment=n))
        elif cmd == "devices":
            self._send(conn, dict({"class": "DEVICES"}, **ident,
                                  devices=[{"class": "DEVICE", "device": "mti-1", "state": "streaming"}]))
        elif cmd == "mark":
            self._send(conn, dict({"class": "ERROR"}, **ident, code="no_stream", cmd="mark", message="no stream"))
        elif cmd == "quit":
            return False
        else:
            self._send(conn, dict({"class": "ERROR"}, **ident, code="unknown_cmd", message="unknown cmd"))
        return True

    def close(self):
        self.listener.close()


class WithServer(unittest.TestCase):
    """A TinyServer in a temporary folder for each test."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.server = TinyServer(self.tmp.name)

    def tearDown(self):
        self.server.close()
        self.tmp.cleanup()


class ClientTest(WithServer):

    def test_default_socket_path(self):
        self.assertEqual(gaitd_client.default_socket_path("/x.sock", {}), "/x.sock")
        self.assertEqual(gaitd_client.default_socket_path(None, {"GAITD_SOCKET": "/e.sock"}), "/e.sock")
        runtime = os.path.join(self.tmp.name, "run")
        os.makedirs(os.path.join(runtime, "gaitd"))
        env = {"XDG_RUNTIME_DIR": runtime}
        nobody = 3000000000 + os.getpid() % 1000000  # an uid nobody has: /tmp/gaitd-UID is this test's
        self.assertEqual(gaitd_client.default_socket_path(None, env, nobody), "/run/gaitd/gaitd.sock")
        user = os.path.join(runtime, "gaitd", "gaitd.sock")
        open(user, "w").close()  # a file that is not a socket is no daemon
        self.assertEqual(gaitd_client.default_socket_path(None, env, nobody), "/run/gaitd/gaitd.sock")
        os.remove(user)
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.bind(user)
            self.assertEqual(gaitd_client.default_socket_path(None, env, nobody), user)
        os.remove(user)
        self.assertEqual(gaitd_client.default_socket_path(None, {}, nobody), "/run/gaitd/gaitd.sock")
        # Without XDG_RUNTIME_DIR a user's gaitd listens at /tmp/gaitd-UID/gaitd.sock.
        fallback_dir = "/tmp/gaitd-%d" % nobody
        os.makedirs(fallback_dir, exist_ok=True)
        try:
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                s.bind(os.path.join(fallback_dir, "gaitd.sock"))
                self.assertEqual(gaitd_client.default_socket_path(None, {}, nobody),
                                 os.path.join(fallback_dir, "gaitd.sock"))
        finally:
            shutil.rmtree(fallback_dir, ignore_errors=True)

    def test_version_and_ping(self):
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            self.assertEqual(c.version["class"], "VERSION")
            self.assertEqual(c.version["proto_major"], 1)
            self.assertEqual(c.ping(), {"class": "PONG", "id": 1})
            self.assertEqual(c.ping()["id"], 2)

    def test_watch_keeps_objects_that_arrive_before_the_reply(self):
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            reply = c.watch(["DISTANCE"], streams="mti-*")
            self.assertEqual(reply["class"], "WATCH")
            segments = []
            for obj in c:
                self.assertEqual(obj["class"], "DISTANCE")
                segments.append(obj["segment"])
                if len(segments) == 4:
                    break
            self.assertEqual(segments, [1, 2, 3, 4])

    def test_error_reply_raises_and_the_connection_stays_usable(self):
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            with self.assertRaises(gaitd_client.GaitdError) as caught:
                c.mark("trial", streams="nomatch*")
            self.assertEqual(caught.exception.code, "no_stream")
            self.assertEqual(caught.exception.reply["cmd"], "mark")
            self.assertEqual(c.devices()[0]["device"], "mti-1")

    def test_too_long_request_is_refused_locally(self):
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            with self.assertRaises(ValueError):
                c.mark("x" * gaitd_client.MAX_LINE_BYTES)
            self.assertEqual(c.ping()["class"], "PONG")

    def test_server_close_ends_iteration(self):
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            c.send({"cmd": "quit"})
            self.assertEqual(list(c), [])
            with self.assertRaises(gaitd_client.ConnectionClosed):
                c.read()

    def test_other_major_is_refused(self):
        directory = os.path.join(self.tmp.name, "v2")
        os.mkdir(directory)
        server = TinyServer(directory, major=2)
        try:
            with self.assertRaises(ConnectionError) as caught:
                gaitd_client.Client(server.path, timeout=5)
            self.assertIn("2.x", str(caught.exception))
        finally:
            server.close()

    def test_no_daemon(self):
        with self.assertRaises(ConnectionError) as caught:
            gaitd_client.Client(os.path.join(self.tmp.name, "absent.sock"))
        self.assertIn("absent.sock", str(caught.exception))

    def test_print_distances_example(self):
        out = subprocess.run([sys.executable, os.path.join(PYDIR, "examples", "print_distances.py"),
                              "--socket", self.server.path, "--count", "3"],
                             capture_output=True, text=True, timeout=30)
        self.assertEqual(out.returncode, 0, out.stderr)
        rows = [l for l in out.stdout.splitlines() if l.startswith("mti-1/acc")]
        self.assertEqual(len(rows), 3, out.stdout)
        self.assertIn("5.03", rows[0])
        self.assertIn("0.12", rows[0])
        absent = subprocess.run([sys.executable, os.path.join(PYDIR, "examples", "print_distances.py"),
                                 "--socket", os.path.join(self.tmp.name, "absent.sock")],
                                capture_output=True, text=True, timeout=30)
        self.assertEqual(absent.returncode, 1)
        self.assertIn("absent.sock", absent.stderr)


class RowsTest(WithServer):
    """The iterator of distances and its rows, CSV and DataFrame (what the README's three lines use)."""

    def test_distances_yields_distance_objects_only_and_stops_at_count(self):
        got = list(gaitd_client.distances(self.server.path, streams="mti-*", count=3, timeout=5))
        self.assertEqual([d["segment"] for d in got], [1, 2, 3])
        self.assertTrue(all(d["class"] == "DISTANCE" for d in got))
        with gaitd_client.Client(self.server.path, timeout=5) as c:
            self.assertEqual(list(c.distances(count=0)), [])

    def test_rows_and_csv(self):
        objects = [dict(DISTANCE, segment=n) for n in (1, 2)]
        objects.append({"class": "OVERFLOW", "samples": 1, "other": 0})  # not a row
        flagged = json.loads(json.dumps(DISTANCE))
        flagged["quality"] = {"valid": False, "flags": ["gap", "saturated"]}
        flagged["estimates"]["ddi"] = {"distance": -0.01, "noise": 0.002}
        objects.append(flagged)
        rows = gaitd_client.to_rows(objects)
        self.assertEqual(len(rows), 3)
        self.assertEqual(list(rows[0]), gaitd_client.row_fields())
        self.assertEqual(rows[0]["stream"], "mti-1/acc")
        self.assertAlmostEqual(rows[0]["distance_m"], 0.0503)
        self.assertAlmostEqual(rows[0]["msi_m"], 0.0503)
        self.assertAlmostEqual(rows[0]["noise_m"], 0.0012)
        self.assertIsNone(rows[0]["cms_m"])
        self.assertEqual(rows[0]["t_start_s"], 1.0)
        self.assertEqual(rows[0]["duration_s"], 1.7)
        self.assertIs(rows[0]["valid"], True)
        self.assertEqual(rows[2]["flags"], "gap;saturated")
        self.assertAlmostEqual(rows[2]["ddi_m"], -0.01)
        # CSV from rows or straight from the objects: the same text.
        text = io.StringIO()
        self.assertEqual(gaitd_client.write_csv(rows, text), 3)
        again = io.StringIO()
        gaitd_client.write_csv(objects, again)
        self.assertEqual(text.getvalue(), again.getvalue())
        parsed = list(csv.DictReader(io.StringIO(text.getvalue())))
        self.assertEqual(parsed[1]["segment"], "2")
        self.assertEqual(parsed[0]["cms_m"], "")
        self.assertEqual(float(parsed[0]["distance_m"]), 0.0503)
        path = os.path.join(self.tmp.name, "d.csv")
        gaitd_client.write_csv(rows, path, methods=("msi",))
        with open(path) as f:
            self.assertEqual(f.readline().strip().split(",")[-1], "msi_m")

    def test_readme_three_lines(self):
        path = os.path.join(self.tmp.name, "distances.csv")
        rows = gaitd_client.to_rows(gaitd_client.distances(self.server.path, count=4, timeout=5))
        gaitd_client.write_csv(rows, path)
        with open(path) as f:
            self.assertEqual(len(list(csv.DictReader(f))), 4)

    def test_to_dataframe(self):
        try:
            import pandas  # noqa: F401
        except ImportError:
            print("pandas is not installed: to_dataframe is tested for its ImportError only", file=sys.stderr)
            with self.assertRaises(ImportError) as caught:
                gaitd_client.to_dataframe([DISTANCE])
            self.assertIn("pandas", str(caught.exception))
            return
        frame = gaitd_client.to_dataframe([dict(DISTANCE, segment=n) for n in (1, 2, 3)])
        self.assertEqual(list(frame.columns), gaitd_client.row_fields())
        self.assertEqual(len(frame), 3)
        self.assertAlmostEqual(float(frame["msi_m"].sum()), 3 * 0.0503)

    def test_standard_library_only_at_run_time(self):
        """Every module-level import of the installed modules is in the standard library; pandas is
        imported inside to_dataframe only."""
        for name in ("gaitd_client.py", "gaitd_transcript.py"):
            with open(os.path.join(PYDIR, name)) as f:
                tree = ast.parse(f.read())
            for node in tree.body:
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    names = [node.module]
                elif isinstance(node, ast.Try):
                    names = [a.name for n in node.body if isinstance(n, ast.Import) for a in n.names]
                    names += [n.module for n in node.body if isinstance(n, ast.ImportFrom)]
                for module in names:
                    top = module.split(".")[0]
                    self.assertTrue(top in sys.stdlib_module_names or top == "gaitd_client", "%s: %s" % (name, module))


class TranscriptTest(WithServer):

    def write(self, name, lines):
        path = os.path.join(self.tmp.name, name)
        with open(path, "w") as f:
            for line in lines:
                f.write(json.dumps(line) + "\n")
        return path

    def test_matching_rule(self):
        m = gaitd_transcript.matches
        self.assertIsNone(m({"a": 1, "b": {"c": [1, "x"]}}, {"a": 1.0, "b": {"c": [1, "x"], "d": 2}, "e": 3}))
        self.assertIsNone(m({"a": "<any>", "time": "never compared"}, {"a": [1, 2], "time": "2024"}))
        self.assertIsNotNone(m({"a": 1}, {}))
        self.assertIsNotNone(m({"a": [1]}, {"a": [1, 2]}))
        self.assertIsNotNone(m({"a": True}, {"a": 1}))
        self.assertIsNotNone(m({"a": "1"}, {"a": 1}))
        self.assertIsNotNone(m({"a": {"b": 1}}, {"a": {"b": 2}}))

    def test_shipped_transcripts_that_need_no_devices(self):
        for name in ("version.jsonl", "too_long.jsonl"):
            status, message = gaitd_transcript.run_transcript(os.path.join(ROOT, "proto", "examples", name),
                                                              self.server.path)
            self.assertEqual(status, "PASS", "%s: %s" % (name, message))

    def test_failures_and_skips_are_reported(self):
        wrong_id = self.write("wrong.jsonl", [{"title": "t", "requires": []}, {"send": {"cmd": "ping", "id": 1}},
                                              {"expect": {"class": "PONG", "id": 2}}])
        status, message = gaitd_transcript.run_transcript(wrong_id, self.server.path)
        self.assertEqual(status, "FAIL")
        self.assertIn("line 3", message)
        unexpected_error = self.write("err.jsonl", [{"title": "t", "requires": []}, {"send": {"cmd": "nope"}},
                                                    {"expect": {"class": "PONG"}}])
        status, message = gaitd_transcript.run_transcript(unexpected_error, self.server.path)
        self.assertEqual(status, "FAIL")
        self.assertIn("unexpected ERROR", message)
        timeout = self.write("slow.jsonl", [{"title": "t", "requires": []},
                                            {"expect": {"class": "SEGMENT"}, "within_s": 0.2}])
        self.assertEqual(gaitd_transcript.run_transcript(timeout, self.server.path)[0], "FAIL")
        skipped = self.write("skip.jsonl", [{"title": "t", "requires": ["simulate"]}])
        self.assertEqual(gaitd_transcript.run_transcript(skipped, self.server.path), ("SKIP", "requires simulate"))
        self.assertEqual(gaitd_transcript.main(["--socket", self.server.path, skipped]), 77)
        self.assertEqual(gaitd_transcript.main(["--socket", self.server.path, skipped, wrong_id]), 1)


if __name__ == "__main__":
    unittest.main(verbosity=2)
