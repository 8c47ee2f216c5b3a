#!/usr/bin/env python3
"""The viewer page (GET /) in a real headless browser: Debian's chromium, driven over the
DevTools protocol on a pipe (--remote-debugging-pipe: JSON messages ended by NUL on fds 3/4,
no websocket library needed).

Checks: the page loads and renders without console errors or exceptions; after the map file
is replaced (`odgs serve --watch` publishes revision 2) the image shows revision 2; a mouse
drag on the image changes the requested rotation, a key press (W) the position.

    viewer_browser.py ODGS       exit 0 pass, 1 fail, 77 skipped (no chromium: says so)
    ODGS_VIEWER_SCREENSHOT=page.png viewer_browser.py ODGS     also saves a screenshot
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

SKIP = 77


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


class DevTools:
    """A chromium process and its DevTools pipe."""

    def __init__(self, chromium, profile):
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()

        def child_fds():  # chromium reads commands on fd 3 and writes answers on fd 4
            r, w = os.dup(to_chrome_r), os.dup(from_chrome_w)  # either may be 3 or 4 already
            os.dup2(r, 3)
            os.dup2(w, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self.proc = subprocess.Popen(
            [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
             "--remote-debugging-pipe", "--user-data-dir=" + profile, "about:blank"],
            close_fds=False, preexec_fn=child_fds,  # close_fds would shut fds 3 and 4 after the dup2
            stdout=subprocess.DEVNULL, stderr=open(profile + ".log", "w"))
        self.log = profile + ".log"
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self.buffer = b""
        self.next_id = 0
        self.events = []
        self.session = None

    def close(self):
        self.proc.kill()
        self.proc.wait()

    def _read_message(self, deadline):
        while b"\0" not in self.buffer:
            if time.time() > deadline:
                fail("chromium did not answer in time")
            chunk = os.read(self.from_chrome, 1 << 16)
            if not chunk:
                with open(self.log) as f:
                    tail = [l for l in f.read().splitlines() if "dbus" not in l][-8:]
                fail("chromium closed its DevTools pipe; its stderr ends:\n  " + "\n  ".join(tail))
            self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method, params=None, session=True, timeout=20.0):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        try:
            os.write(self.to_chrome, json.dumps(msg).encode() + b"\0")
        except BrokenPipeError:
            self._read_message(time.time() + 1)  # says why (its stderr)
        deadline = time.time() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self.next_id:
                if "error" in m:
                    fail(f"{method}: {m['error']}")
                return m.get("result", {})
            if "method" in m:
                self.events.append(m)

    def evaluate(self, expression):
        r = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True})
        if "exceptionDetails" in r:
            fail(f"page script {expression!r}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expression, what, timeout=30.0):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.evaluate(expression):
                return
            time.sleep(0.1)
        fail(f"timed out waiting for {what} ({expression}); viewer state: "
             f"{self.evaluate('JSON.stringify({r: odgsViewer.renders, rev: odgsViewer.revision, shown: odgsViewer.renderedRevision, e: odgsViewer.errors, msg: document.getElementById(`msg`).textContent})')}")

    def errors(self):
        out = []
        for e in self.events:
            p = e.get("params", {})
            if e["method"] == "Runtime.exceptionThrown":
                out.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:300])
            elif e["method"] == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console.error: " + json.dumps(p.get("args", []))[:300])
            elif e["method"] == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                out.append("log: " + p["entry"].get("text", "")[:300] + " " + p["entry"].get("url", ""))
        return out


def main():
    odgs = sys.argv[1]
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium:
        print("SKIP: no chromium on PATH (tools/setup.sh installs Debian's chromium): the viewer page is untested",
              file=sys.stderr)
        return SKIP
    tmp = tempfile.mkdtemp(prefix="odgs-viewer-")
    server = browser = None
    try:
        def run(*args):
            r = subprocess.run([odgs, *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if r.returncode != 0:
                fail(f"odgs {' '.join(args)}: {r.stdout[-500:]}")

        run("synth", "--out", f"{tmp}/log", "--width", "64", "--frames", "8", "--persp-every", "0", "--quiet")
        run("map", "--log", f"{tmp}/log", "--out", f"{tmp}/m", "--poses", "gt", "--refine-iterations", "20", "--quiet")
        map_ply = f"{tmp}/m/map.ply"
        server = subprocess.Popen([odgs, "serve", "--map", map_ply, "--port", "0", "--watch", "--quiet"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        port = None
        for line in server.stderr:
            m = re.search(r"listening on http://127\.0\.0\.1:(\d+)", line)
            if m:
                port = int(m.group(1))
                break
        if not port:
            fail("odgs serve printed no 'listening on' line")

        browser = DevTools(chromium, f"{tmp}/profile")
        target = browser.call("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        browser.session = browser.call("Target.attachToTarget", {"targetId": target, "flatten": True},
                                       session=False)["sessionId"]
        for domain in ("Runtime", "Log", "Page"):
            browser.call(domain + ".enable")
        # A desktop-sized window: in the default 800 x 600 the image wraps below the fold,
        # where synthetic mouse events would miss it.
        browser.call("Emulation.setDeviceMetricsOverride", {"width": 1280, "height": 900, "deviceScaleFactor": 1,
                                                            "mobile": False})
        browser.call("Page.navigate", {"url": f"http://127.0.0.1:{port}/"})
        browser.wait_for("window.odgsViewer && odgsViewer.renders >= 1 && odgsViewer.renderedRevision === 1",
                         "the first render (revision 1)")
        if browser.evaluate("document.getElementById('view').naturalWidth") != 640:
            fail("the render image did not load as a 640-pixel image")
        if browser.evaluate("document.getElementById('status').textContent.indexOf('num gaussians') < 0"):
            fail("the status bar shows no Gaussian count: "
                 + browser.evaluate("document.getElementById('status').textContent"))
        if not browser.evaluate("odgsViewer.path && odgsViewer.path.frames.length > 0"):
            fail("the page got no camera path (GET /path from trajectory.tum)")

        # A new map revision: the node replaces its map atomically; so does this copy + rename.
        first_src = browser.evaluate("document.getElementById('view').src")
        shutil.copy(map_ply, map_ply + ".new")
        time.sleep(0.05)  # a later mtime than the loaded file on coarse-timestamp filesystems
        os.replace(map_ply + ".new", map_ply)
        browser.wait_for("odgsViewer.renderedRevision === 2 && document.getElementById('view').dataset.revision === '2'",
                         "the image of revision 2")
        if browser.evaluate("document.getElementById('view').src") == first_src:
            fail("revision 2 arrived but the image element still shows the first render")

        # A drag on the image turns the camera.
        before = browser.evaluate("JSON.stringify(odgsViewer.lastPose)")
        renders = browser.evaluate("odgsViewer.renders")
        browser.evaluate("document.getElementById('view').scrollIntoView()")
        rect = browser.evaluate("(r => [r.left + r.width / 2, r.top + r.height / 2])"
                                "(document.getElementById('view').getBoundingClientRect())")
        x, y = rect
        browser.call("Input.dispatchMouseEvent", {"type": "mousePressed", "x": x, "y": y, "button": "left", "clickCount": 1})
        for k in range(1, 6):
            browser.call("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x + 20 * k, "y": y + 5 * k, "button": "left",
                                                      "buttons": 1})
        browser.call("Input.dispatchMouseEvent", {"type": "mouseReleased", "x": x + 100, "y": y + 25, "button": "left",
                                                  "clickCount": 1})
        browser.wait_for(f"odgsViewer.renders > {renders} && !odgsViewer.inFlight", "a render after the drag")
        after = json.loads(browser.evaluate("JSON.stringify(odgsViewer.lastPose)"))
        if max(abs(a - b) for a, b in zip(after["q"], json.loads(before)["q"])) < 1e-3:
            fail(f"the drag did not change the requested rotation: {before} -> {after}")

        # W flies forward.
        renders = browser.evaluate("odgsViewer.renders")
        browser.call("Input.dispatchKeyEvent", {"type": "keyDown", "key": "w", "code": "KeyW", "text": "w"})
        browser.call("Input.dispatchKeyEvent", {"type": "keyUp", "key": "w", "code": "KeyW"})
        browser.wait_for(f"odgsViewer.renders > {renders} && !odgsViewer.inFlight", "a render after W")
        moved = json.loads(browser.evaluate("JSON.stringify(odgsViewer.lastPose)"))
        if max(abs(a - b) for a, b in zip(moved["t"], after["t"])) < 1e-6:
            fail(f"W did not move the camera: {after['t']} -> {moved['t']}")

        # projection "via ERP": the next pinhole render goes through the ERP (the answer says so).
        renders = browser.evaluate("odgsViewer.renders")
        browser.evaluate("(s => { s.value = '2'; s.dispatchEvent(new Event('change')); })(document.getElementById('via'))")
        browser.wait_for(f"odgsViewer.renders > {renders} && !odgsViewer.inFlight && odgsViewer.lastViaErp !== ''",
                         "a render through the ERP after choosing 'via ERP'")
        if abs(float(browser.evaluate("odgsViewer.lastViaErp")) - 2.0) > 1e-6:
            fail("the via-ERP render answered X-Odgs-Via-Erp " + browser.evaluate("odgsViewer.lastViaErp"))

        shot = os.environ.get("ODGS_VIEWER_SCREENSHOT")  # a PNG of the page, to look at
        if shot:
            import base64
            with open(shot, "wb") as f:
                f.write(base64.b64decode(browser.call("Page.captureScreenshot", {"format": "png"})["data"]))

        errors = browser.errors()
        if errors:
            fail("the page logged errors:\n  " + "\n  ".join(errors))
        if browser.evaluate("odgsViewer.errors") != 0:
            fail("a render failed: " + browser.evaluate("document.getElementById('msg').textContent"))
        print(f"viewer browser test passed ({browser.evaluate('odgsViewer.renders')} renders, revision 2 shown, "
              f"drag and W changed the pose, 'via ERP' rendered through the ERP)")
        return 0
    finally:
        if browser:
            browser.close()
        if server:
            server.kill()
            server.wait()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
