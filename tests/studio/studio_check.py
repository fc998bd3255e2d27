#!/usr/bin/env python3
"""Checks a running `nacre studio` (started by studio_test.sh) as a browser and as an attacker would see it:

- security, with raw HTTP requests: a foreign Host header gets 403 (DNS rebinding), also on the POST
  routes, and a foreign Origin on a POST 403; no Host 400; PUT, DELETE 405; a POST that is not JSON 415,
  malformed JSON, a value out of the validator's range, an unknown field 400 with the reason; a chunked body
  400, an oversized one 413; saving to an absolute path, through '..' or through a symbolic link that
  leaves the folder is refused (400) and writes nothing outside;
- the page, in headless Chromium (selenium): it shows a slider per numeric field and the six-row CIELAB
  table; moving the pigment's pvc slider (keyboard, as a user would) must change the image's pixels and the
  table's ΔE00; the save buttons write the paint (valid: `nacre validate`) and the formulation sheet into
  the folder;
- a screenshot, not blank.
Exit status 1 on any failure; a missing Chromium, chromedriver or selenium is a failure that says to run
scripts/setup.
"""
import argparse
import json
import os
import subprocess
import sys
import time
import urllib.parse

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "dashboard"))
import dashboard_check  # noqa: E402  (its browser, raw requests and screenshot check; its failures count too)
from dashboard_check import browser, raw_request  # noqa: E402

failures = []


def fail(message):
    print("FAIL: " + message)
    failures.append(message)


def post(port, path, body, host=None, extra=b"", content_type=b"application/json"):
    host = host or f"127.0.0.1:{port}"
    data = body.encode() if isinstance(body, str) else body
    req = (f"POST {path} HTTP/1.1\r\nHost: {host}\r\n".encode() + b"Content-Type: " + content_type + b"\r\n" + extra +
           f"Content-Length: {len(data)}\r\nConnection: close\r\n\r\n".encode() + data)
    return raw_request(port, req)


def post_body(port, path, body):
    import http.client
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("POST", path, body=json.dumps(body), headers={"Content-Type": "application/json"})
    r = c.getresponse()
    return r.status, json.loads(r.read() or b"{}")


def security(port, work, outside):
    def expect(what, got, want):
        if got != want:
            fail(f"{what}: HTTP {got}, expected {want}")
    expect("foreign Host on /", raw_request(port, b"GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n"), 403)
    expect("foreign Host with this port", raw_request(port, f"GET /studio.json HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n".encode()), 403)
    expect("foreign Host on /set", post(port, "/set", '{"path":"layers[0].thickness_um","value":30}', host="rebind.example"), 403)
    expect("foreign Host on /save", post(port, "/save", '{"file":"x.json"}', host=f"rebind.example:{port}"), 403)
    expect("foreign Origin on /set", post(port, "/set", '{"path":"layers[0].thickness_um","value":30}',
                                          extra=b"Origin: http://evil.example\r\n"), 403)
    expect("no Host", raw_request(port, b"GET / HTTP/1.1\r\n\r\n"), 400)
    expect("PUT", raw_request(port, f"PUT /set HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Length: 0\r\n\r\n".encode()), 405)
    expect("DELETE", raw_request(port, f"DELETE / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode()), 405)
    expect("POST as a form", post(port, "/set", "path=x", content_type=b"application/x-www-form-urlencoded"), 415)
    expect("malformed JSON", post(port, "/set", "{nope"), 400)
    expect("chunked body", raw_request(port, f"POST /set HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                                             "Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n".encode()), 400)
    expect("oversized body", post(port, "/set", " " * 5000), 413)
    status, j = post_body(port, "/set", {"path": "layers[2].pigments[0].pvc", "value": 1.5})
    expect("pvc 1.5", status, 400)
    if j.get("error") != "layers[2].pigments[0].pvc: 1.5 is outside [0, 1)":
        fail(f"pvc 1.5: the message is {j.get('error')!r}, not the validator's")
    status, j = post_body(port, "/set", {"path": "layers[0].name", "value": 1})
    expect("a string field", status, 400)
    if "not a numeric field" not in j.get("error", ""):
        fail(f"a string field: {j}")
    os.symlink(os.path.join(outside, "linked.json"), os.path.join(work, "link.json"))
    for name in (os.path.join(outside, "abs.json"), "../outside/up.json", "sub/../x.json", "link.json", ".."):
        status, j = post_body(port, "/save", {"file": name, "what": "paint"})
        expect(f"save to {name!r}", status, 400)
        print(f"save to {name!r}: {status} {j.get('error')}")
    if os.listdir(outside):
        fail(f"something was written outside the folder: {os.listdir(outside)}")
    os.remove(os.path.join(work, "link.json"))


def page_info(driver):
    return driver.execute_script("""
      const img = document.getElementById('image');
      const c = document.createElement('canvas');
      c.width = img.naturalWidth; c.height = img.naturalHeight;
      const g = c.getContext('2d'); g.drawImage(img, 0, 0);
      const d = c.width ? g.getImageData(0, 0, c.width, c.height).data : [];
      let sum = 0; for (let i = 0; i < d.length; i += 7) sum = (sum * 31 + d[i]) % 1000000007;
      const rows = [...document.querySelectorAll('#lab tbody tr')].map(r => [...r.cells].map(c => c.textContent));
      return {version: document.getElementById('version').textContent, complete: img.complete && img.naturalWidth > 0,
              pixels: sum, rows, sliders: document.querySelectorAll('input[type=range]').length,
              error: document.getElementById('error').textContent, src: img.src};
    """)


def wait_for(driver, pred, seconds, what):
    end = time.time() + seconds
    info = page_info(driver)
    while time.time() < end:
        info = page_info(driver)
        if pred(info):
            return info
        time.sleep(0.1)
    fail(f"{what} (page: {info})")
    return info


def the_page(url, work, nacre, expected_fields, screenshot):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    driver = browser()
    try:
        driver.get(url)
        before = wait_for(driver, lambda i: i["complete"] and len(i["rows"]) == 6 and i["version"], 20,
                          "the page shows no image or no CIELAB table")
        if before["sliders"] != expected_fields:
            fail(f"{before['sliders']} sliders, expected one per numeric field ({expected_fields})")
        slider = driver.find_element(By.CSS_SELECTOR, 'input[data-path="layers[2].pigments[0].pvc"]')
        t0 = time.time()
        slider.send_keys(Keys.ARROW_RIGHT * 20)
        after = wait_for(driver, lambda i: i["complete"] and i["version"] != before["version"] and
                         i["pixels"] != before["pixels"] and i["src"].endswith("v=" + i["version"]), 20,
                         "moving the slider did not change the image")
        # Wait for the last of the merged moves.
        time.sleep(1.5)
        after = page_info(driver)
        print(f"slider moved: image version {before['version']} -> {after['version']} in {time.time() - t0:.2f} s")
        de_before = [r[-1] for r in before["rows"]]
        de_after = [r[-1] for r in after["rows"]]
        if de_before == de_after:
            fail(f"the dE00 column did not change: {de_after}")
        if after["error"]:
            fail(f"the page shows an error: {after['error']}")
        driver.find_element(By.ID, "file").clear()
        driver.find_element(By.ID, "file").send_keys("edited.json")
        driver.find_element(By.ID, "save-paint").click()
        time.sleep(0.5)
        driver.find_element(By.ID, "file").clear()
        driver.find_element(By.ID, "file").send_keys("edited-sheet.txt")
        driver.find_element(By.ID, "save-formulation").click()
        end = time.time() + 10
        while time.time() < end and not os.path.exists(os.path.join(work, "edited-sheet.txt")):
            time.sleep(0.1)
        saved = os.path.join(work, "edited.json")
        if not os.path.exists(saved):
            fail("the page's save wrote no edited.json")
        else:
            pvc = json.load(open(saved))["layers"][2]["pigments"][0]["pvc"]
            if abs(pvc - 0.005) < 1e-9:
                fail("the saved paint has the start pvc, not the edited one")
            r = subprocess.run([nacre, "validate", saved], capture_output=True, text=True)
            if r.returncode != 0:
                fail(f"nacre validate refuses the saved paint: {r.stderr}")
        sheet = os.path.join(work, "edited-sheet.txt")
        if not os.path.exists(sheet) or "pearl" not in open(sheet).read():
            fail("the page's save wrote no formulation sheet")
        dashboard_check.check_screenshot(driver.get_screenshot_as_png(), screenshot)
    finally:
        driver.quit()


def main():
    ap = argparse.ArgumentParser()
    for a in ("--url", "--dir", "--outside", "--nacre", "--paint", "--screenshot"):
        ap.add_argument(a, required=True)
    args = ap.parse_args()
    port = urllib.parse.urlparse(args.url).port
    import http.client
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("GET", "/studio.json")
    state = json.loads(c.getresponse().read())
    security(port, args.dir, args.outside)
    the_page(args.url, args.dir, args.nacre, len(state["fields"]), args.screenshot)


if __name__ == "__main__":
    main()
    sys.exit(1 if failures or dashboard_check.failures else 0)
