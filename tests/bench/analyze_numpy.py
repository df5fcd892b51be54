#!/usr/bin/env python3
"""NumPy side of the offline-analysis throughput comparison (docs/PERFORMANCE.md "Offline analysis").

    analyze_numpy.py SEGMENTS.bin [--min-cpu S]

SEGMENTS.bin is written by `analyze_throughput CAPTURE --dump SEGMENTS.bin`: the exact motion
acceleration of closed segments of a capture, each method's parameters and the C++ displacements.
Two NumPy implementations of METHODS.md run on those segments, distances only (no noise prediction,
no decoding, calibration or segmentation — those stay on the C++ side of the comparison):

  reference   tests/reference/methods_ref.py's method(), one axis per call, exactly as the reference
              check uses it;
  vectorised  the same formulas on the N×3 segment at once (cumsum / lfilter along axis 0), with
              butter() coefficients, Simpson rules and blend weights cached and OFI's front rest
              padding replaced by the filter's steady state (exact); also timed without OFI, whose
              materialised ceil(fs/fc)-sample tail padding dominates NumPy's time.

Both are checked against the C++ displacements first (1e-9 relative, OFI 1e-3, as methods_ref.py),
so the rates compare the same computation. Prints samples per CPU second of each. Exit 0, 1 on a
disagreement, 77 without NumPy/SciPy (Debian: python3-numpy python3-scipy).
"""
import math
import os
import struct
import sys
import time

try:
    import numpy as np
    from scipy import signal
except ImportError:
    system = "/usr/bin/python3"
    if os.environ.get("GAITD_REF_REEXEC") != "1" and os.path.exists(system) and \
            os.path.realpath(sys.executable) != os.path.realpath(system):
        os.environ["GAITD_REF_REEXEC"] = "1"
        os.execv(system, [system] + sys.argv)
    print("analyze_numpy: skipped, NumPy/SciPy not installed (Debian: python3-numpy python3-scipy)")
    sys.exit(77)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reference"))
import methods_ref  # noqa: E402  (after the path set-up)

METHODS = ["cms", "lri", "lra", "msi", "ofi", "ddi"]  # the dump's order (core::kAllMethods)


def read_segments(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"GSEG0001":
        raise SystemExit(f"{path}: not a segment dump")
    (count,) = struct.unpack_from("<I", data, 8)
    pos = 12
    out = []
    for _ in range(count):
        n, rest = struct.unpack_from("<II", data, pos)
        fs, fc, close, beta = struct.unpack_from("<4d", data, pos + 8)
        pos += 40
        disp = np.frombuffer(data, dtype="<f8", count=18, offset=pos).reshape(6, 3)
        pos += 18 * 8
        acc = np.frombuffer(data, dtype="<f8", count=3 * n, offset=pos).reshape(n, 3).copy()
        pos += 3 * n * 8
        out.append({"n": n, "rest": rest, "fs": fs, "fc": fc, "close": close, "beta": beta,
                    "cpp": disp, "acc": acc})
    return out


# --- vectorised over the three axes -------------------------------------------------------------

def cumtrapz3(y, h):
    out = np.zeros_like(y)
    out[1:] = np.cumsum(h * (y[:-1] + y[1:]) / 2.0, axis=0)
    return out


def simpson_rule(n):
    """Per interval j: True where the first-half rule of METHODS.md applies (cached per N)."""
    j = np.arange(n - 1)
    return ((j % 2 == 0) & (j + 2 <= n - 1))[:, None]


def cumsimpson3(y, h, first):
    n = len(y)
    if n < 3:
        return cumtrapz3(y, h)
    yp = np.vstack([y[1:2], y, y[-1:]])  # yp[j+1] = y[j]; the guards are never selected
    a, b, c, d = yp[:-3], yp[1:-2], yp[2:-1], yp[3:]  # y[j-1], y[j], y[j+1], y[j+2]
    inc = np.where(first, h * (5 * b + 8 * c - d) / 12.0, h * (-a + 8 * b + 5 * c) / 12.0)
    out = np.zeros_like(y)
    out[1:] = np.cumsum(inc, axis=0)
    return out


class Vectorised:
    """METHODS.md on an N×3 segment; butter() coefficients and blend weights cached as C++ does."""

    def __init__(self):
        self.butter = {}
        self.zi = {}
        self.rules = {}
        self.blend = {}

    def run(self, seg, ofi=True):
        a, fs, rest = seg["acc"], seg["fs"], seg["rest"]
        n = len(a)
        h = 1.0 / fs
        t = (np.arange(n) * h)[:, None]
        T = (n - 1) * h
        out = np.empty((6, 3))
        v = cumtrapz3(a, h)
        out[0] = cumtrapz3(v, h)[-1]                                   # cms
        out[1] = cumtrapz3(v * (1.0 - t / T), h)[-1]                   # lri
        out[2] = cumtrapz3(v - v[-1] * t / T, h)[-1]                   # lra
        abar = v[-1] / T
        out[3] = cumtrapz3(cumtrapz3(a - abar, h), h)[-1]              # msi
        a_s, a_e = a[:rest].mean(axis=0), a[n - rest:].mean(axis=0)    # ddi
        vd = cumtrapz3(a - (a_s + (a_e - a_s) * t / T), h)
        v_e = vd[n - rest:].mean(axis=0)
        out[5] = cumtrapz3(vd - v_e * t / T, h)[-1]
        if not ofi:
            return out[[0, 1, 2, 3, 5]]
        fc = seg["fc"]                                                 # ofi
        key = (fc, fs)
        if key not in self.butter:
            self.butter[key] = signal.butter(2, fc, "highpass", fs=fs)
        b, den = self.butter[key]
        if n not in self.rules:
            self.rules[n] = simpson_rule(n)
        first = self.rules[n]
        # filtfilt(b, a, padded, padlen=0) without the front padding: the forward pass starts from
        # the steady state of the first rest level, and over that constant padding it stays there
        # (output exactly 0, a high-pass), so it may as well start at the segment; the backward
        # pass's outputs over the front padding are dropped. The tail padding is materialised.
        pad = math.ceil(fs / fc)
        zi = self.zi.setdefault(key, signal.lfilter_zi(b, den))[:, None]
        tail = np.concatenate([a, np.repeat(a_e[None, :], pad, axis=0)])
        fwd, _ = signal.lfilter(b, den, tail, axis=0, zi=zi * a_s[None, :])
        back, _ = signal.lfilter(b, den, fwd[::-1], axis=0, zi=zi * fwd[-1][None, :])
        af = back[::-1][:n]
        vdir = cumsimpson3(af, h, first)
        vrev = -cumsimpson3(af[::-1], h, first)[::-1]
        bkey = (n, seg["beta"])
        if bkey not in self.blend:
            s = lambda x: np.arctan((2 * x - T) / (2 * seg["beta"] * T))
            self.blend[bkey] = (s(t) - s(0.0)) / (s(T) - s(0.0))
        w = self.blend[bkey]
        blended = np.abs(vdir[-1]) <= seg["close"] * np.max(np.abs(vdir), axis=0)
        vel = np.where(blended[None, :], (1 - w) * vdir + w * vrev, vdir)
        out[4] = cumsimpson3(vel, h, first)[-1]
        return out


def reference(seg):
    out = np.empty((6, 3))
    for i, m in enumerate(METHODS):
        for axis in range(3):
            out[i, axis] = methods_ref.method(m, seg["acc"][:, axis], seg["fs"], seg["rest"], seg["fc"],
                                              close=seg["close"], beta=seg["beta"])[0]
    return out


def check(name, results, segments):
    """Relative agreement with the C++ displacements, as methods_ref.py measures it."""
    worst = {m: 0.0 for m in METHODS}
    bad = 0
    for res, seg in zip(results, segments):
        T = (seg["n"] - 1) / seg["fs"]
        natural = np.max(np.abs(seg["acc"]), axis=0) * T * T
        for i, m in enumerate(METHODS):
            err = np.abs(res[i] - seg["cpp"][i]) / np.maximum(np.abs(seg["cpp"][i]), 1e-6 * natural)
            if m == "ofi" and np.any(err > methods_ref.TOLERANCE[m]) and near_edge(seg):
                continue  # the blend branch is decided by rounding (|vd(T)| on the threshold)
            worst[m] = max(worst[m], float(np.max(err)))
            bad += int(np.sum(err > methods_ref.TOLERANCE[m]))
    print(f"{name}: worst relative difference to C++ " + ", ".join(f"{m} {worst[m]:.2g}" for m in METHODS)
          + f"; {bad} values out of tolerance")
    return bad == 0


def near_edge(seg):
    return any(methods_ref.ofi_margin(seg["acc"][:, k], seg["fs"], seg["rest"], seg["fc"], seg["close"]) < 1e-6
               for k in range(3))


def timed(fn, segments, min_cpu):
    passes, c0 = 0, time.process_time()
    while True:
        results = [fn(s) for s in segments]
        passes += 1
        cpu = time.process_time() - c0
        if cpu >= min_cpu:
            return results, passes, cpu


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        print(__doc__)
        return 2
    min_cpu = float(args[args.index("--min-cpu") + 1]) if "--min-cpu" in args else 2.0
    segments = read_segments(args[0])
    samples = sum(s["n"] for s in segments)
    print(f"analyze_numpy: {len(segments)} segments, {samples} samples "
          f"(N {min(s['n'] for s in segments)}–{max(s['n'] for s in segments)}), "
          f"NumPy {np.__version__}, SciPy {__import__('scipy').__version__}")
    ok = True
    vec = Vectorised()
    fcs = sorted(s["fc"] for s in segments)
    print(f"OFI cut-offs: {fcs[0]:.4g}–{fcs[-1]:.4g} Hz, median {fcs[len(fcs) // 2]:.4g} Hz "
          f"(rest padding ceil(fs/fc) = {math.ceil(segments[0]['fs'] / fcs[len(fcs) // 2])} samples per end)")
    variants = (("reference", reference), ("vectorised", vec.run),
                ("vectorised, no OFI (5 methods)", lambda s: vec.run(s, ofi=False)))
    for name, fn in variants:
        results, passes, cpu = timed(fn, segments, min_cpu)
        if len(results[0]) == 6:
            ok = check(name, results, segments) and ok
        rate = samples * passes / cpu
        print(f"{name}: {passes} passes, {cpu:.2f} s cpu, {rate / 1e6:.3f} M samples/cpu-s, "
              f"{1e6 * cpu / (passes * len(segments)):.0f} us/segment")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
