#!/usr/bin/env python3
"""Checks a running `nacre scan --dashboard` (started by dashboard_test.sh) from outside, as a browser and as
an attacker would see it:

- security, with raw HTTP requests while the scan runs: a foreign Host header gets 403 (DNS rebinding), a
  missing one 400; POST, PUT, DELETE, PATCH and OPTIONS get 405 (read-only); malformed requests and an
  oversized header 400, an oversized body 413, an oversized request line 414; meanwhile three stalled clients (one silent, one
  with half a request, one event stream never read) are held open to the end;
- the page, in headless Chromium (selenium), opened while the scan is still measuring: it updates live
  (several sample counts seen on the way), shows every sample once the scan ends, and its table agrees
  with the files: the geometries with SAMPLES.csv, the measured CIELAB with `nacre spectrum-to-lab` of
  R = pi f from SAMPLES.csv, the nominal's CIELAB and dE00 with SAMPLES-compare.csv, the fit's with the
  last refit's report; the plots are drawn, the rig and recovery panels filled;
- a screenshot, not blank (many distinct colours, none covering most of it);
- a page opened after the scan ended shows the final state, with the split sphere of the nominal against
  the fit rendered after the last refit (a PNG whose two halves differ);
- every planned sample is in SAMPLES.csv (the requests above harmed nothing).
Then it ends the dashboard's linger with SIGTERM. Exit status 1 on any failure; a missing Chromium,
chromedriver or selenium is a failure that says to run scripts/setup.
"""
import argparse
import base64
import csv
import json
import math
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
import zlib

failures = []


def fail(message):
    print("FAIL: " + message)
    failures.append(message)


def raw_request(port, data, timeout=5.0):
    """Sends bytes, returns the status code of the answer (0: none)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        try:
            s.sendall(data)
        except OSError:
            pass
        reply = b""
        try:
            while b"\r\n" not in reply:
                chunk = s.recv(4096)
                if not chunk:
                    break
                reply += chunk
        except OSError:
            pass
    line = reply.split(b"\r\n", 1)[0].split()
    return int(line[1]) if len(line) >= 2 and line[1].isdigit() else 0


def get(port, path, host):
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), head.decode("latin-1"), body


def check_security(port):
    ok_host = f"127.0.0.1:{port}"
    status, head, body = get(port, "/", ok_host)
    if status != 200 or b"<title>nacre scan</title>" not in body:
        fail(f"GET / with Host {ok_host}: {status}")
    if "Content-Security-Policy" not in head:
        fail("GET / has no Content-Security-Policy header")
    status, _, _ = get(port, "/", f"localhost:{port}")
    if status != 200:
        fail(f"GET / with Host localhost: {status}")
    cases = [
        ("foreign Host", f"GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n", (403,)),
        ("foreign Host on the event stream", "GET /events HTTP/1.1\r\nHost: evil.example\r\n\r\n", (403,)),
        ("foreign Host on the state", "GET /state.json HTTP/1.1\r\nHost: attacker.test\r\n\r\n", (403,)),
        ("right name, other port", f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port + 1}\r\n\r\n", (403,)),
        ("no Host header", "GET / HTTP/1.1\r\n\r\n", (400,)),
        ("two Host headers", f"GET / HTTP/1.1\r\nHost: {ok_host}\r\nHost: evil.example\r\n\r\n", (400, 403)),
        ("POST", f"POST /events HTTP/1.1\r\nHost: {ok_host}\r\nContent-Length: 2\r\n\r\n{{}}", (405,)),
        ("PUT", f"PUT /state.json HTTP/1.1\r\nHost: {ok_host}\r\nContent-Length: 2\r\n\r\n{{}}", (405,)),
        ("DELETE", f"DELETE / HTTP/1.1\r\nHost: {ok_host}\r\n\r\n", (405,)),
        ("PATCH", f"PATCH / HTTP/1.1\r\nHost: {ok_host}\r\nContent-Length: 0\r\n\r\n", (405,)),
        ("OPTIONS", f"OPTIONS / HTTP/1.1\r\nHost: {ok_host}\r\n\r\n", (405,)),
        ("garbage", "GARBAGE\r\n\r\n", (400,)),
        ("a chunked body", f"GET / HTTP/1.1\r\nHost: {ok_host}\r\nTransfer-Encoding: chunked\r\n\r\n1\r\nx\r\n0\r\n\r\n",
         (400,)),
        ("an oversized header", f"GET / HTTP/1.1\r\nHost: {ok_host}\r\nX-Big: {'a' * 20000}\r\n\r\n", (400,)),
        ("an oversized body", f"GET / HTTP/1.1\r\nHost: {ok_host}\r\nContent-Length: 100000\r\n\r\n{'b' * 100000}",
         (413,)),
        ("an oversized POST", f"POST / HTTP/1.1\r\nHost: {ok_host}\r\nContent-Length: 100000000\r\n\r\n", (413,)),
        ("an oversized request line", f"GET /{'c' * 20000} HTTP/1.1\r\nHost: {ok_host}\r\n\r\n", (414,)),
        ("no HTTP version", "GET /\r\n\r\n", (400,)),
    ]
    for name, request, expected in cases:
        got = raw_request(port, request.encode())
        if got not in expected:
            fail(f"{name}: got {got}, expected {' or '.join(map(str, expected))}")
        else:
            print(f"security: {name}: {got}")


def stalled_clients(port, host):
    """Three clients that stop: one connects and sends nothing, one sends half a request, one opens the
    event stream and never reads it (with a small receive buffer)."""
    silent = socket.create_connection(("127.0.0.1", port))
    half = socket.create_connection(("127.0.0.1", port))
    half.sendall(b"GET / HTTP/1.1\r\nHo")
    reader = socket.socket()
    reader.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
    reader.connect(("127.0.0.1", port))
    reader.sendall(f"GET /events HTTP/1.1\r\nHost: {host}\r\n\r\n".encode())
    return [silent, half, reader]


def decode_png(data):
    """Pixels of an 8-bit RGB or RGBA PNG, as a list of rows of bytes."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat = 8, b""
    width = height = channels = 0
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", chunk[:10])
            assert depth == 8 and colour in (2, 6), (depth, colour)
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + length
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        c = channels
        if f == 1:
            for i in range(c, stride):
                line[i] = (line[i] + line[i - c]) & 255
        elif f == 2:
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 255
        elif f == 3:
            for i in range(stride):
                left = line[i - c] if i >= c else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif f == 4:
            for i in range(stride):
                a = line[i - c] if i >= c else 0
                b = prev[i]
                cc = prev[i - c] if i >= c else 0
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else cc)) & 255
        rows.append(bytes(line))
        prev = line
    return width, height, channels, rows


def check_screenshot(png, path):
    with open(path, "wb") as out:
        out.write(png)
    width, height, channels, rows = decode_png(png)
    counts = {}
    for row in rows[::2]:
        for x in range(0, width * channels, 2 * channels):
            px = row[x:x + 3]
            counts[px] = counts.get(px, 0) + 1
    total = sum(counts.values())
    top = max(counts.values())
    print(f"screenshot: {width}x{height}, {len(counts)} distinct colours, the commonest on {100 * top / total:.0f}%")
    if len(counts) < 100 or top > 0.9 * total:
        fail(f"the screenshot looks blank: {len(counts)} colours, the commonest on {100 * top / total:.0f}%")


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def lab_by_tool(nacre, row, tmpdir):
    nm = [k[2:] for k in row if k.startswith("f_")]
    path = os.path.join(tmpdir, "spectrum.csv")
    with open(path, "w") as f:
        f.write("nm,value\n")
        for w in nm:
            f.write(f"{w},{math.pi * float(row['f_' + w])}\n")
    out = subprocess.run([nacre, "spectrum-to-lab", "--input", path], capture_output=True, text=True, check=True).stdout
    values = out.strip().split("\n")[1].split(",")
    return [float(v) for v in values[3:6]]


def geometry_key(theta_i, phi_i, theta_o, phi_o):
    return tuple(round(float(v), 1) for v in (theta_i, phi_i, theta_o, phi_o))


def close(shown, value, what, tolerance=0.0051):
    if shown == "" or value is None or abs(float(shown) - value) > tolerance:
        fail(f"{what}: the page shows '{shown}', the files say {value}")
        return False
    return True


def table_rows(driver):
    return driver.execute_script("""
        return [...document.querySelectorAll('#samples tbody tr')].map(tr => {
          const row = {};
          for (const td of tr.cells) row[td.className] = td.textContent;
          return row;
        });""")


def check_table(driver, d, nacre):
    rows = table_rows(driver)
    samples = read_csv(os.path.join(d, "s.csv"))
    compare = {geometry_key(r["theta_i"], r["phi_i"], r["theta_o"], r["phi_o"]): r
               for r in read_csv(os.path.join(d, "s-compare.csv"))}
    report = json.load(open(os.path.join(d, "report.json")))
    fitted = {geometry_key(g["theta_i"], g["phi_i"], g["theta_o"], g["phi_o"]): g for g in report["geometries"]}
    by_geometry = {geometry_key(r["theta_i"], r["phi_i"], r["theta_o"], r["phi_o"]): r for r in samples}
    if len(rows) != len(samples):
        fail(f"the table has {len(rows)} rows, SAMPLES.csv {len(samples)}")
    if [int(r["n"]) for r in rows] != list(range(1, len(rows) + 1)):
        fail("the table's rows are not numbered 1..n: " + " ".join(r["n"] for r in rows))
    seen, checked = set(), 0
    for r in rows:
        key = geometry_key(r["theta_i"], r["phi_i"], r["theta_o"], r["phi_o"])
        if key not in by_geometry or key in seen:
            fail(f"table row {r['n']}: geometry {key} is not once in SAMPLES.csv")
            continue
        seen.add(key)
        lab = lab_by_tool(nacre, by_geometry[key], d)
        c, g = compare.get(key), fitted.get(key)
        if c is None or g is None:
            fail(f"table row {r['n']}: geometry {key} missing from the comparison CSV or the fit report")
            continue
        ok = all(close(r[n], lab[k], f"row {r['n']} {n}* (spectrum-to-lab)") for k, n in enumerate("Lab"))
        ok &= all(close(r[n + "_nominal"], float(c[n + "_model"]), f"row {r['n']} nominal {n}*") for n in "Lab")
        ok &= close(r["dE00_nominal"], float(c["dE00"]), f"row {r['n']} nominal dE00")
        ok &= all(close(r[n + "_fit"], g["lab_model"][k], f"row {r['n']} fit {n}*") for k, n in enumerate("Lab"))
        ok &= close(r["dE00_fit"], g["delta_e00"], f"row {r['n']} fit dE00")
        checked += ok
    print(f"table: {checked} of {len(rows)} rows agree with SAMPLES.csv, the comparison and the fit report")


def check_panels(driver):
    info = driver.execute_script("""
        const kv = id => Object.fromEntries([...document.querySelectorAll('#' + id + ' tr')]
                                            .map(tr => [tr.cells[0].textContent, tr.cells[1].textContent]));
        const drawn = [...document.querySelectorAll('canvas')].map(c => {
          const px = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
          let n = 0;
          for (let i = 3; i < px.length; i += 4) if (px[i] > 0) n++;
          return n;
        });
        return {rig: kv('rig'), recovery: kv('recovery'), fit: kv('fit'), notice: document.getElementById('notice').textContent,
                chart: typeof Chart !== 'undefined', drawn: drawn, progress: document.getElementById('progress').textContent};""")
    for key in ("motion", "lamp", "faults", "detector zenith", "shutter"):
        if not info["rig"].get(key):
            fail(f"the rig panel has no '{key}': {info['rig']}")
    for key in ("re-homings", "faults cleared", "request retries", "corrupted frames rejected"):
        if key not in info["recovery"]:
            fail(f"the recovery panel has no '{key}': {info['recovery']}")
    if not info["chart"] or "Chart.js" in info["notice"]:
        fail("Chart.js did not load: " + info["notice"])
    if len(info["drawn"]) < 4 or min(info["drawn"]) < 500:
        fail(f"a plot is empty (painted pixels per canvas: {info['drawn']})")
    if not any(k.startswith("p1 ") for k in info["fit"]):
        fail(f"the fit panel shows no parameter: {info['fit']}")
    print(f"panels: rig {info['rig'].get('lamp')}, {info['progress']}; painted pixels per plot {info['drawn']}")
    return info


def check_sphere(driver, state):
    """The split sphere: a PNG rendered after the last successful refit, its halves (nominal, fit) apart."""
    src, shown = driver.execute_script(
        "return [document.getElementById('sphere').src, document.body.dataset.sphere]")
    refits = [e["data"]["n"] for e in state if e["type"] == "refit" and "parameters" in e["data"]]
    if not src.startswith("data:image/png;base64,"):
        fail(f"the split sphere is not shown (src {src[:40]!r})")
        return
    if not refits or shown != str(refits[-1]):
        fail(f"the split sphere is that of sample {shown}, the last refit was after {refits[-1:]}")
    width, height, channels, rows = decode_png(base64.b64decode(src.split(",", 1)[1]))
    # The sphere's two halves in a band across its middle (the sphere spans about the middle half).
    y0, y1 = height * 2 // 5, height * 3 // 5
    def mean(x0, x1):
        total, n = [0, 0, 0], 0
        for row in rows[y0:y1]:
            for x in range(x0, x1):
                for c in range(3):
                    total[c] += row[x * channels + c]
                n += 1
        return [t / n for t in total]
    left, right = mean(width * 3 // 10, width * 9 // 20), mean(width * 11 // 20, width * 7 // 10)
    colours = {row[i:i + 3] for row in rows for i in range(0, width * channels, channels)}
    print(f"split sphere: {width}x{height}, after sample {shown}, {len(colours)} colours, "
          f"left half mean RGB {[round(v) for v in left]}, right {[round(v) for v in right]}")
    if len(colours) < 100:
        fail(f"the split sphere looks blank: {len(colours)} colours")
    if max(abs(a - b) for a, b in zip(left, right)) < 2:
        fail("the split sphere's halves (nominal pvc 0.045, fit near 0.06) look the same")


def browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError as e:
        raise SystemExit(f"FAIL: python3-selenium is missing ({e}): run scripts/setup")
    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    driver_path = shutil.which("chromedriver") or "/usr/bin/chromedriver"
    for exe, package in ((chromium, "chromium"), (driver_path, "chromium-driver")):
        if not os.access(exe, os.X_OK):
            raise SystemExit(f"FAIL: {exe} is missing (Debian's {package}): run scripts/setup")
    o = Options()
    o.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1900",
                "--hide-scrollbars", "--no-first-run", "--disable-extensions"):
        o.add_argument(arg)
    return webdriver.Chrome(service=Service(driver_path), options=o)


def page_state(driver):
    return driver.execute_script("return [document.body.dataset.samples, document.body.dataset.phase]")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--dir", required=True)
    ap.add_argument("--nacre", required=True)
    ap.add_argument("--scan-pid", type=int, required=True)
    ap.add_argument("--screenshot", required=True)
    a = ap.parse_args()
    port = int(a.url.rstrip("/").rsplit(":", 1)[1])
    driver = None
    try:
        driver = browser()
        # Opened while the scan is measuring.
        driver.get(a.url)
        planned, first, counts = None, None, set()
        held = stalled_clients(port, f"127.0.0.1:{port}")
        check_security(port)
        deadline = time.time() + 100
        while time.time() < deadline:
            samples, phase = page_state(driver)
            if samples is not None and samples != "":
                n = int(samples)
                counts.add(n)
                if first is None and phase:
                    first = n
                    planned = json.loads(get(port, "/state.json", f"127.0.0.1:{port}")[2])[0]["data"]["planned"]
                if phase == "finished" and planned is not None and n == planned:
                    break
            time.sleep(0.1)
        else:
            fail(f"the page did not show the whole scan in time: samples {samples}, phase {phase}")
            return
        print(f"page: first showed {first} of {planned} samples, then {sorted(counts)}")
        if first is None or first >= planned:
            fail(f"the page was not opened mid-scan (it first showed {first} of {planned}): the test proves nothing")
        if len(counts) < 3:
            fail(f"the page did not update live: sample counts seen {sorted(counts)}")
        time.sleep(0.5)  # the last frame's plots
        check_table(driver, a.dir, a.nacre)
        check_panels(driver)
        height = driver.execute_script("return document.documentElement.scrollHeight")
        driver.set_window_size(1400, min(max(height + 120, 900), 3200))
        time.sleep(0.5)
        check_screenshot(driver.get_screenshot_as_png(), a.screenshot)
        for s in held:
            s.close()
        # Opened after the end: the final state.
        driver.get(a.url)
        for _ in range(100):
            samples, phase = page_state(driver)
            if samples == str(planned) and phase == "finished":
                break
            time.sleep(0.1)
        notice = driver.execute_script("return document.getElementById('notice').textContent")
        if samples != str(planned) or "final state" not in notice:
            fail(f"a page opened after the scan shows {samples} samples, phase {phase}, notice '{notice}'")
        recorded = read_csv(os.path.join(a.dir, "s.csv"))
        if len(recorded) != planned:
            fail(f"SAMPLES.csv holds {len(recorded)} of {planned} samples")
        state = json.loads(get(port, "/state.json", f"localhost:{port}")[2])
        if sum(e["type"] == "sample" for e in state) != planned:
            fail("/state.json does not hold every sample")
        check_sphere(driver, state)
    finally:
        if driver is not None:
            driver.quit()
        try:
            os.kill(a.scan_pid, signal.SIGTERM)  # ends the dashboard's linger
        except ProcessLookupError:
            pass
    print("dashboard: ok" if not failures else f"dashboard: {len(failures)} failure(s)")


if __name__ == "__main__":
    main()
    sys.exit(1 if failures else 0)
