#!/usr/bin/env python3
"""Load and soak run of a scan: `nacre scan` against `nacre sim` on a loopback Unix socket, with link
faults and a disconnect every so many samples, at a high speed-up. Prints a table (docs/benchmarks/rig.md,
"Soak") and exits 1 if any check fails:

  - every planned geometry ends in the store exactly once, as a sample or as a failure with its reason, and
    no failure is the link's (a sample lost to the faults would be one);
  - the CSV has exactly the stored samples, each geometry once (nothing repeated);
  - no value is an outlier: the sample is the white tile itself (Lambertian, 0.98 against the 0.98
    reference), so every band of every geometry should read 0.98 / pi sr^-1 but for the lamp's slow drift
    since the reference (the simulated lamp loses about 1.6 % in 10 h of the rig's time, which a soak at
    --speedup 1000 crosses in 36 s); each value is compared with the median of the same band over the 21
    samples nearest in time and must be within 6 u of it, where a corrupted value that got past the CRC
    would be far off;
  - the link was in fact disturbed (retries, rejected frames, the planned reconnects);
  - the resident memory of both processes stays flat: over the second half of the samples it grows by at
    most --max-growth-mb (the simulator's signal cache, bounded at 4096 geometries of about 3 kB, fills
    during the first part of a long run).

    tests/scan/soak.py --nacre build/bin/nacre --samples 10000 --disconnect-every 1000

The disconnect fault is timed in the rig's clock (disconnect_every_s), so a first short scan with the same
faults measures the rig seconds per sample and sets the period from it; the reconnects counted at the end
say how close that came. Bounded: loopback only, --samples geometries, --timeout-s of wall time.
"""
import argparse
import json
import math
import os
import random
import sqlite3
import struct
import subprocess
import sys
import tempfile
import time

WHITE_F = 0.98 / math.pi  # sr^-1: a Lambertian 0.98 tile measured against a 0.98 reference


def rss_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def geometries(n, seed):
    """Random geometries inside the rig's travel, incidence in the plane phi_i = 0."""
    rng = random.Random(seed)
    rows = []
    for _ in range(n):
        rows.append((rng.uniform(10, 70), 0.0, rng.uniform(0, 70), rng.uniform(-179, 179)))
    return rows


def write_csv(path, rows):
    with open(path, "w") as f:
        f.write("theta_i,phi_i,theta_o,phi_o\n")
        for r in rows:
            f.write("%.4f,%.4f,%.4f,%.4f\n" % r)


class Sim:
    def __init__(self, nacre, sock, speedup, faults, seed):
        if os.path.exists(sock):
            os.unlink(sock)
        self.proc = subprocess.Popen([nacre, "sim", "--white", "--socket", sock, "--speedup", str(speedup),
                                      "--faults", faults, "--seed", str(seed), "--quiet"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(200):
            if os.path.exists(sock):
                return
            time.sleep(0.05)
        raise RuntimeError("nacre sim did not create " + sock)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def stored_count(db):
    try:
        c = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)
        try:
            return c.execute("select count(*) from samples").fetchone()[0]
        finally:
            c.close()
    except sqlite3.Error:
        return 0


def scan(nacre, sock, geometry_csv, out, timeout_s, monitor=None):
    """Runs nacre scan; `monitor(scan_pid)` is called about once a second while it runs."""
    err = open(out + ".stderr", "w")
    p = subprocess.Popen([nacre, "scan", "--sim-socket", sock, "--geometry", geometry_csv, "--out", out,
                          "--quiet"], stdout=subprocess.DEVNULL, stderr=err)
    start = time.monotonic()
    while p.poll() is None:
        if time.monotonic() - start > timeout_s:
            p.kill()
            p.wait()
            raise RuntimeError("nacre scan ran over --timeout-s")
        if monitor:
            monitor(p.pid)
        time.sleep(1.0)
    err.close()
    wall = time.monotonic() - start
    if p.returncode != 0:
        raise RuntimeError("nacre scan exited %d: %s" % (p.returncode, open(out + ".stderr").read()[-2000:]))
    with open(os.path.splitext(out)[0] + ".json") as f:
        meta = json.load(f)
    return wall, meta


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nacre", default="build/bin/nacre")
    ap.add_argument("--samples", type=int, default=10000)
    ap.add_argument("--disconnect-every", type=int, default=1000, help="samples between disconnects")
    ap.add_argument("--faults", default="corrupt=1e-3,drop=0.01", help="link faults besides the disconnects")
    ap.add_argument("--speedup", type=float, default=1000)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--max-growth-mb", type=float, default=4.0)
    ap.add_argument("--timeout-s", type=float, default=5400)
    ap.add_argument("--dir", help="keep the files here (default: a temporary directory, removed)")
    a = ap.parse_args()
    if a.samples < 10 or a.disconnect_every < 1:
        ap.error("--samples must be >= 10 and --disconnect-every >= 1")

    work = a.dir or tempfile.mkdtemp(prefix="nacre-soak-")
    os.makedirs(work, exist_ok=True)
    sock = os.path.join(work, "rig.sock")
    failures = []

    # 1. Rig seconds per sample under the same link faults, from a short scan.
    calib_n = min(100, a.samples)
    write_csv(os.path.join(work, "calib.csv"), geometries(calib_n, a.seed + 1))
    sim = Sim(a.nacre, sock, a.speedup, a.faults, a.seed)
    try:
        calib_wall, _ = scan(a.nacre, sock, os.path.join(work, "calib.csv"), os.path.join(work, "calib.csv.out.csv"),
                             a.timeout_s)
    finally:
        sim.stop()
    rig_s_per_sample = calib_wall * a.speedup / calib_n
    period_s = max(0.1, rig_s_per_sample * a.disconnect_every)
    expected_disconnects = a.samples // a.disconnect_every

    # 2. The soak.
    rows = geometries(a.samples, a.seed)
    gcsv = os.path.join(work, "soak.csv")
    write_csv(gcsv, rows)
    out = os.path.join(work, "samples.csv")
    db = os.path.join(work, "samples.db")
    faults = a.faults + ",disconnect_every_s=%.6g" % period_s
    sim = Sim(a.nacre, sock, a.speedup, faults, a.seed)
    trace = []  # (samples stored, scan RSS MB, sim RSS MB)
    try:
        wall, meta = scan(a.nacre, sock, gcsv, out, a.timeout_s,
                          lambda pid: trace.append((stored_count(db), rss_mb(pid), rss_mb(sim.proc.pid))))
    finally:
        sim.stop()
    summary = meta["summary"]

    # 3. Checks on what was stored.
    c = sqlite3.connect(db)
    plan_n = c.execute("select count(*) from plan").fetchone()[0]
    sample_idx = [r[0] for r in c.execute("select idx from samples")]
    failure_rows = c.execute("select idx, reason from failures").fetchall()
    nm = [r[0] for r in c.execute("select nm from grid order by i")]
    values = []  # (f, u) per stored sample, in the order of measurement
    for f_blob, u_blob in c.execute("select f, u from samples order by t_unix"):
        f = struct.unpack("<%dd" % (len(f_blob) // 8), f_blob)
        u = struct.unpack("<%dd" % (len(u_blob) // 8), u_blob)
        if len(f) != len(nm) or len(u) != len(nm):
            failures.append("a sample has %d values, the grid %d" % (len(f), len(nm)))
            break
        values.append((f, u))
    c.close()
    worst_z = 0.0
    mean_ratio = []
    half = 10
    for i, (f, u) in enumerate(values):
        near = values[max(0, i - half):i + half + 1]
        for k in range(len(nm)):
            med = sorted(v[0][k] for v in near)[len(near) // 2]
            worst_z = max(worst_z, abs(f[k] - med) / u[k] if u[k] > 0 else float("inf"))
        mean_ratio.append(sum(f) / len(f) / WHITE_F)
    failed_idx = [r[0] for r in failure_rows]
    link_failures = [r for r in failure_rows if "forbidden_zone" not in r[1] and "outside" not in r[1]]
    if plan_n != a.samples:
        failures.append("the store's plan has %d geometries, %d were asked" % (plan_n, a.samples))
    if len(set(sample_idx)) != len(sample_idx):
        failures.append("a geometry was stored twice")
    if len(set(failed_idx)) != len(failed_idx):
        failures.append("a geometry was recorded as failed twice")
    if set(sample_idx) & set(failed_idx):
        failures.append("a geometry is both a sample and a failure")
    accounted = len(set(sample_idx)) + len(set(failed_idx))
    if accounted != a.samples:
        failures.append("%d of %d geometries are neither sample nor failure (lost)" % (a.samples - accounted,
                                                                                       a.samples))
    if link_failures:
        failures.append("%d geometries failed for another reason than the rig's limits, e.g. %s" %
                        (len(link_failures), link_failures[0][1]))
    with open(out) as f:
        csv_rows = [line for line in f.read().splitlines()[1:] if line]
    keys = [tuple(line.split(",")[:4]) for line in csv_rows]
    if len(csv_rows) != len(sample_idx) or len(set(keys)) != len(keys):
        failures.append("the CSV has %d rows (%d distinct geometries) for %d stored samples" %
                        (len(csv_rows), len(set(keys)), len(sample_idx)))
    if not worst_z < 6:
        failures.append("a stored value is %.1f u from its neighbours in time" % worst_z)
    if summary["request_retries"] == 0 or summary["corrupted_frames_rejected"] == 0:
        failures.append("the faults did not disturb the link")
    if expected_disconnects > 0 and summary["reconnects"] == 0:
        failures.append("no reconnect happened")

    # Memory: flat over the second half of the samples.
    steady = [t for t in trace if t[0] >= 0.5 * a.samples]
    growth = {}
    for k, name in ((1, "scan"), (2, "sim")):
        vals = [t[k] for t in steady if not math.isnan(t[k])]
        growth[name] = (vals[0], max(vals), vals[-1]) if vals else (float("nan"),) * 3
        if vals and max(vals) - vals[0] > a.max_growth_mb:
            failures.append("%s's memory grew by %.1f MB over the second half" % (name, max(vals) - vals[0]))

    print("| figure | value |")
    print("|---|---|")
    print("| geometries planned | %d |" % a.samples)
    print("| samples stored | %d (each once) |" % len(set(sample_idx)))
    print("| failed, with the reason | %d (the rig's limits: collision zone, travel) |" % len(set(failed_idx)))
    print("| link faults | %s, and a disconnect every %.0f s of the rig (%d samples planned) |" %
          (a.faults, period_s, a.disconnect_every))
    print("| reconnects | %d (%d planned) |" % (summary["reconnects"], expected_disconnects))
    print("| request retries | %d (%.2f a sample) |" % (summary["request_retries"],
                                                           summary["request_retries"] / max(1, len(sample_idx))))
    print("| corrupted frames rejected | %d |" % summary["corrupted_frames_rejected"])
    print("| round trip / retry timeout | %.3f ms / %s ms |" % (summary.get("round_trip_ms", float("nan")),
                                                               summary.get("retry_timeout_ms", "?")))
    print("| largest difference from the median of its 21 neighbours in time | %.2f u |" % worst_z)
    if mean_ratio:
        print("| first / last sample against the tile's 0.98 / pi (the lamp's drift) | %.4f / %.4f |" %
              (mean_ratio[0], mean_ratio[-1]))
    print("| wall time | %.0f s (%.1f ms a geometry) at --speedup %g |" % (wall, 1e3 * wall / a.samples, a.speedup))
    for name in ("scan", "sim"):
        first, peak, last = growth[name]
        print("| %s resident memory at half / peak after / end | %.1f / %.1f / %.1f MB |" % (name, first, peak, last))
    if trace:
        print("\nsamples stored, scan RSS MB, sim RSS MB (every tenth of the run):")
        step = max(1, len(trace) // 10)
        for t in trace[::step] + [trace[-1]]:
            print("%7d  %7.1f  %7.1f" % t)
    for f in failures:
        print("FAIL: " + f, file=sys.stderr)
    if not a.dir:
        import shutil
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
