#!/usr/bin/env python3
"""station/<test>: serdp_recorder --sim --ui run as a process, driven through its HTTP API and
WebSocket (a minimal client below), and its page loaded in headless Chromium over the DevTools
protocol.   station_test.py api|security|slow_client|browser|player|slam_view|fuse BIN_DIR OUT_DIR"""
import base64
import json
import math
import os
import random
import re
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

TEST, BIN, OUT = sys.argv[1], sys.argv[2], sys.argv[3]


def fail(msg):
    print(f"station/{TEST}: FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


class Recorder:
    """serdp_recorder with --ui; collects stderr, parses the station's address from it."""

    def __init__(self, *args, ui="127.0.0.1:0", cmd=None):
        self.mov = os.path.join(OUT, "rec.mov")
        # Every Recorder of a test writes OUT/rec.mov: --force replaces the previous one (docs/cli.md).
        # cmd: another tool that prints "station: open URL" (serdp_player --ui).
        cmd = cmd or [os.path.join(BIN, "serdp_recorder"), "--sim", "--force", "-o", self.mov, "--ui", ui, *args]
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.err_lines = []
        self.url = None
        self.ready = threading.Event()
        self.t = threading.Thread(target=self._read_err, daemon=True)
        self.t.start()
        if not self.ready.wait(30):
            self.p.kill()
            fail("no station address printed: " + "".join(self.err_lines[-20:]))
        m = re.match(r"http://([^:/]+):(\d+)/(\?token=(\w+))?", self.url)
        self.host, self.port, self.token = m.group(1), int(m.group(2)), m.group(4)

    def _read_err(self):
        for line in self.p.stderr:
            self.err_lines.append(line)
            m = re.search(r"station: open (\S+)", line)
            if m:
                self.url = m.group(1)
                self.ready.set()

    def stderr(self):
        return "".join(self.err_lines)

    def finish(self, timeout=30):
        """Waits for the exit; returns (exit code, summary)."""
        # Not communicate(): it would read stderr too, racing the thread that collects it.
        got = []
        reader = threading.Thread(target=lambda: got.append(self.p.stdout.read()), daemon=True)
        reader.start()
        try:
            self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            fail("the recorder did not exit")
        reader.join(10)
        self.t.join(10)
        out = got[0] if got else ""
        try:
            return self.p.returncode, json.loads(out)
        except ValueError:
            fail(f"no JSON summary (exit {self.p.returncode}): {out!r}\n{self.stderr()[-2000:]}")

    def request(self, method, path, token=None, headers=None):
        """(status, body) of one HTTP request to the station."""
        url = f"http://127.0.0.1:{self.port}{path}"
        if token:
            url += ("&" if "?" in url else "?") + "token=" + token
        req = urllib.request.Request(url, method=method, data=b"" if method == "POST" else None)
        for k, v in (headers or {}).items():
            req.add_header(k, v)
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                return r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            return e.code, e.read().decode()

    def api(self, method, path):
        status, body = self.request(method, path, self.token)
        try:
            return status, json.loads(body)
        except ValueError:
            return status, {"raw": body}

    def status(self):
        s, b = self.api("GET", "/api/status")
        check(s == 200, f"GET /api/status: {s} {b}")
        return b

    def wait(self, what, pred, timeout=15):
        end = time.time() + timeout
        while time.time() < end:
            s = self.status()
            if pred(s):
                return s
            time.sleep(0.2)
        fail(f"timed out waiting for {what}; last status {json.dumps(s)}")


class WebSocket:
    """A client of RFC 6455 just big enough for these tests (masked frames out, any in)."""

    def __init__(self, port, path, headers=None, rcvbuf=None):
        self.s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf:
            self.s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.s.settimeout(30)
        self.s.connect(("127.0.0.1", port))
        key = base64.b64encode(os.urandom(16)).decode()
        extra = "".join(f"{k}: {v}\r\n" for k, v in (headers or {}).items())
        self.s.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                        f"{extra}\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.s.recv(1)
            if not chunk:
                break
            head += chunk
        self.status = int(head.split(b" ")[1]) if head.startswith(b"HTTP/1.1 ") else 0
        self.buf = b""

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.s.recv(1 << 20)
            if not chunk:
                raise EOFError("closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def send_text(self, text):
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else
                                bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536 else
                                bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.s.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def recv(self):
        """(opcode, payload) of the next whole message."""
        payload, opcode = b"", None
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            mask = self._read(4) if b1 & 0x80 else None
            data = self._read(n)
            if mask:
                data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
            if opcode is None:
                opcode = b0 & 0x0F
            payload += data
            if b0 & 0x80:
                return opcode, payload


def test_api():
    rec = Recorder("--stereo", "--size", "320x240", "--fps", "15", "--start-paused", "--duration", "60")
    s = rec.wait("the recorder to run", lambda s: s["running"])
    check(not s["recording"] and s["file"] == "", f"--start-paused should wait: {s}")
    check(s["sonar"]["enabled"], "the --sim sonar is not enabled")

    # Camera control: the bytes the camera-control output gets (logged by the sim's output).
    # Instantaneous autofocus is the manual's example (there to camera 4: 04 04 00 00 00 01 00 00).
    st, b = rec.api("POST", "/api/camera?camera=1&control=autofocus")
    check(st == 200 and b.get("sent") == "01 04 00 00 00 01 00 00", f"autofocus: {st} {b}")
    # Focus 0.5 to all: group header FF 06 00 00, lens/focus/fixed16/assign 00 00 80 00,
    # 0.5 * 2048 = 0x0400 little-endian, 2 bytes padding.
    st, b = rec.api("POST", "/api/camera?camera=both&control=focus&value=0.5")
    check(st == 200 and b.get("sent") == "ff 06 00 00 00 00 80 00 00 04 00 00", f"focus: {st} {b}")
    want = ("camera control -> camera 1: 01 04 00 00 00 01 00 00",
            "camera control -> camera all: ff 06 00 00 00 00 80 00 00 04 00 00")
    end = time.time() + 10  # the log reaches this process through a pipe and a reader thread
    while time.time() < end and not all(line in rec.stderr() for line in want):
        time.sleep(0.1)
    log = rec.stderr()
    for line in want:
        check(line in log, f"the camera-control output never got '{line}'")
    sent_before = log.count("camera control ->")
    # Out of range / unknown: refused with a message, nothing sent.
    for q, why in (("camera=1&control=focus&value=1.5", "focus"), ("camera=3&control=focus&value=0.5", "camera"),
                   ("camera=2&control=white_balance&value=90000", "white-balance temperature"),
                   ("camera=2&control=warp&value=1", "unknown"), ("camera=1&control=iris&value=x", "number")):
        st, b = rec.api("POST", "/api/camera?" + q)
        check(st == 400 and not b.get("ok") and why.lower() in b.get("error", "").lower(),
              f"{q} should be refused naming '{why}': {st} {b}")
    for q, why in (("range_m=50", "outside"), ("range_m=12&freq=high", "outside"), ("gain_percent=0", "gain"),
                   ("ping_rate=warp", "ping rate"), ("data_bits=12", "data_bits"), ("freq=3", "freq")):
        st, b = rec.api("POST", "/api/sonar?" + q)
        check(st == 400 and why.lower() in b.get("error", "").lower(), f"sonar {q} should be refused: {st} {b}")
    st, b = rec.api("GET", "/api/camera?camera=1&control=autofocus")
    check(st == 405, f"GET on a control should be refused: {st}")
    time.sleep(0.3)
    check(rec.stderr().count("camera control ->") == sent_before, "a refused control reached the camera")

    # Sonar range: the next pings cover the new range.
    s = rec.wait("a ping", lambda s: "last_ping" in s["sonar"])
    old = s["sonar"]["last_ping"]["range_m"]
    new = 2.5 if abs(old - 2.5) > 0.5 else 6.0
    st, b = rec.api("POST", f"/api/sonar?range_m={new}&gain_percent=30")
    check(st == 200 and b.get("ok"), f"sonar range: {st} {b}")
    s = rec.wait(f"pings at {new} m", lambda s: abs(s["sonar"]["last_ping"]["range_m"] - new) < 0.05 * new)
    check(abs(s["sonar"]["last_ping"]["gain_percent"] - 30) < 1, f"gain not applied: {s['sonar']}")
    print(f"station/api: sonar range {old:.2f} -> {s['sonar']['last_ping']['range_m']:.2f} m")

    # Record, pause, record, stop: a finalized file with both tracks.
    st, b = rec.api("POST", "/api/record?action=start")
    check(st == 200, f"record: {st} {b}")
    s = rec.wait("frames", lambda s: s["recording"] and min(s["frames"].values() or [0]) >= 15)
    check(s["file"] == rec.mov, f"file {s['file']}")
    st, b = rec.api("POST", "/api/record?action=bogus")
    check(st == 400, f"bad action: {st}")
    st, b = rec.api("POST", "/api/record?action=stop")
    check(st == 200, f"stop: {st} {b}")
    code, summary = rec.finish()
    check(code == 0 and summary["stop_reason"] == "operator" and summary["finalized"],
          f"stop should finalize and exit 0: {code} {summary}")
    check(min(summary["frames"].values()) >= 15, f"frames {summary['frames']}")
    if shutil.which("ffprobe"):
        probe = subprocess.run(["ffprobe", "-v", "error", "-show_entries", "stream=codec_name", "-of", "csv=p=0",
                                rec.mov], capture_output=True, text=True)
        check(probe.returncode == 0 and probe.stdout.split().count("prores") == 2,
              f"ffprobe: {probe.returncode} {probe.stdout} {probe.stderr}")
    print(f"station/api: ok, {summary['frames']} frames, {summary['pings']} pings, stop_reason operator")


def test_security():
    rec = Recorder("--size", "160x120", "--fps", "10", "--duration", "60", ui="0.0.0.0:0")
    check(rec.token and len(rec.token) >= 32, f"a non-loopback bind needs a printed token: {rec.url}")
    for path in ("/", "/station.js", "/api/status", "/api/controls"):
        st, _ = rec.request("GET", path)
        check(st == 401, f"{path} without the token: {st}")
        st, _ = rec.request("GET", path, "x" * len(rec.token))
        check(st == 401, f"{path} with a wrong token: {st}")
    st, _ = rec.request("POST", "/api/record?action=stop")
    check(st == 401, f"stop without the token: {st}")
    st, _ = rec.request("GET", "/api/status", headers={"Authorization": "Bearer " + rec.token})
    check(st == 200, f"bearer token: {st}")
    st, body = rec.request("GET", "/", rec.token)
    check(st == 200 and "station.js" in body, f"page with the token: {st}")
    st, _ = rec.request("GET", "/api/status", headers={"Cookie": "serdp_token=" + rec.token})
    check(st == 200, f"cookie token: {st}")
    # Another site's page in the operator's browser (cookie sent along) is refused by origin.
    st, _ = rec.request("POST", "/api/record?action=stop", rec.token, headers={"Origin": "http://evil.example"})
    check(st == 403, f"cross-origin POST: {st}")
    ws = WebSocket(rec.port, "/ws")
    check(ws.status == 401, f"WebSocket without the token: {ws.status}")
    ws = WebSocket(rec.port, "/ws?token=" + rec.token)
    check(ws.status == 101, f"WebSocket with the token: {ws.status}")
    op, msg = ws.recv()
    check(op == 1 and json.loads(msg)["type"] == "status", "first WebSocket message is not a status")
    # No request names a file: paths outside the page's list are 404, whatever they spell.
    for path in ("/../../etc/passwd", "/etc/passwd", "/%2e%2e/CMakeLists.txt", "/index.html/../station.js"):
        st, _ = rec.request("GET", path, rec.token)
        check(st == 404, f"{path}: {st}")
    check(rec.status()["station"]["refused"] >= 11, "refusals not counted")
    rec.p.terminate()
    code, summary = rec.finish()
    check(code == 130 and summary["finalized"], f"SIGTERM: {code} {summary}")

    # Loopback without a token: only loopback Host names (a DNS-rebound page is refused).
    rec = Recorder("--size", "160x120", "--fps", "10", "--duration", "60")
    check(rec.token is None, f"no token expected on loopback: {rec.url}")
    st, _ = rec.request("GET", "/api/status")
    check(st == 200, f"loopback status: {st}")
    st, _ = rec.request("GET", "/api/status", headers={"Host": f"evil.example:{rec.port}"})
    check(st == 403, f"foreign Host on loopback: {st}")
    rec.p.terminate()
    rec.finish()
    # A token given on loopback is required too; a bad --ui is a usage error.
    p = subprocess.run([os.path.join(BIN, "serdp_recorder"), "--sim", "--ui", "nohost:x", "-o",
                        os.path.join(OUT, "x.mov")], capture_output=True, text=True, timeout=30)
    check(p.returncode == 2 and "--ui" in p.stderr, f"bad --ui: {p.returncode} {p.stderr}")
    # A port already taken: the documented "cannot create" code, before anything is recorded.
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    out = os.path.join(OUT, "taken.mov")
    p = subprocess.run([os.path.join(BIN, "serdp_recorder"), "--sim", "--duration", "2", "--ui",
                        str(taken.getsockname()[1]), "-o", out], capture_output=True, text=True, timeout=60)
    check(p.returncode == 73 and "cannot listen" in p.stderr and not os.path.exists(out),
          f"port in use: {p.returncode} {p.stderr}")
    taken.close()
    print("station/security: ok")


def test_slow_client():
    # A client that completes the handshake and never reads: once the kernel buffers are full
    # its queue fills and messages are dropped (counted) while the recording keeps every frame.
    fps = 15
    rec = Recorder("--stereo", "--size", "320x240", "--fps", str(fps), "--duration", "90")
    stalled = WebSocket(rec.port, "/ws", rcvbuf=4096)
    check(stalled.status == 101, f"handshake {stalled.status}")
    reader = WebSocket(rec.port, "/ws")  # a healthy page beside it keeps receiving
    got = {"images": 0, "status": 0}

    def read():
        try:
            while True:
                op, _ = reader.recv()
                got["images" if op == 2 else "status"] += 1
        except (EOFError, OSError):
            pass

    threading.Thread(target=read, daemon=True).start()
    # How soon drops start depends on how fast the (nice 19) previews come on this machine.
    s = rec.wait("the stalled client's messages to be dropped", lambda s: s["station"]["ws_dropped"] > 0, timeout=75)
    images_at_first_drop = got["images"]
    time.sleep(3)
    st, b = rec.api("POST", "/api/record?action=stop")
    check(st == 200, f"stop: {st} {b}")
    code, summary = rec.finish()
    check(code == 0 and summary["finalized"], f"recording: {code} {summary}")
    # The sim renders late on a loaded machine (source_render_late, before capture); what the
    # station could cause is the capture queue or the writer falling behind.
    caused = {k: v for k, v in summary["drops"].items() if k == "capture_queue_full" or k.startswith("writer_")}
    check(not caused, f"capture dropped samples with a stalled page: {summary['drops']}")
    frames = min(summary["frames"].values())
    check(frames == summary["samples_captured"] and frames > 0,
          f"captured {summary['samples_captured']}, written {frames}")
    check(got["images"] > images_at_first_drop, f"the healthy page stopped getting images: {got}")
    print(f"station/slow_client: ok, {frames} frames in {summary['duration_s']:.1f} s, no capture drops, healthy "
          f"page got {got['images']} images + {got['status']} status, stalled client: "
          f"{s['station']['ws_dropped']} message(s) dropped by {s['duration_s']:.1f} s")


class Chrome:
    """Debian's chromium, headless, driven over the DevTools protocol (one page target)."""

    def __init__(self):
        chrome = os.environ.get("CHROMIUM", "/usr/bin/chromium")
        check(os.access(chrome, os.X_OK), f"{chrome} not found (scripts/setup installs chromium)")
        self.profile = tempfile.mkdtemp()
        flags = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
                 f"--user-data-dir={self.profile}", "--window-size=1280,1100", "--remote-debugging-port=0",
                 "about:blank"]
        self.p = subprocess.Popen([chrome, *flags], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        devtools = None
        end = time.time() + 30
        while time.time() < end and devtools is None:
            line = self.p.stderr.readline()
            m = re.search(r"DevTools listening on ws://127.0.0.1:(\d+)(/\S+)", line)
            if m:
                devtools = int(m.group(1)), m.group(2)
        if not devtools:
            self.close()
            fail("chromium did not start its DevTools endpoint")
        # The page target (not the browser) evaluates scripts.
        with urllib.request.urlopen(f"http://127.0.0.1:{devtools[0]}/json/list", timeout=10) as r:
            page = next(t for t in json.load(r) if t["type"] == "page")
        path = page["webSocketDebuggerUrl"].split(f":{devtools[0]}", 1)[1]
        self.cdp = WebSocket(devtools[0], path)
        check(self.cdp.status == 101, f"DevTools handshake {self.cdp.status}")
        self.ids = iter(range(1, 1 << 30))

    def call(self, method, **params):
        i = next(self.ids)
        self.cdp.send_text(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            op, msg = self.cdp.recv()
            m = json.loads(msg)
            if m.get("id") == i:
                check("error" not in m, f"{method}: {m.get('error')}")
                return m["result"]

    def eval(self, expression, loading=False):
        """The JSON value of `expression` (a string the page builds with JSON.stringify); None
        if it throws while `loading` (the page is not there yet)."""
        r = self.call("Runtime.evaluate", returnByValue=True, expression=expression)
        if loading and "exceptionDetails" in r:
            return None
        check("exceptionDetails" not in r, f"{expression[:80]}: {r.get('exceptionDetails')}")
        return json.loads(r["result"]["value"])

    def screenshot(self, png):
        shot = self.call("Page.captureScreenshot", format="png")
        with open(png, "wb") as f:
            f.write(base64.b64decode(shot["data"]))

    def close(self):
        self.p.kill()
        self.p.wait()
        shutil.rmtree(self.profile, ignore_errors=True)


def test_browser():
    rec = Recorder("--stereo", "--size", "320x240", "--fps", "15", "--duration", "90", "--slam")
    ch = Chrome()
    call = ch.call
    try:
        def probe():
            r = call("Runtime.evaluate", returnByValue=True,
                     expression="JSON.stringify({probe: Object.assign({}, document.getElementById('probe').dataset),"
                                "rec: document.getElementById('rec').textContent,"
                                "cam0: document.getElementById('cam0').naturalWidth,"
                                "cam1: document.getElementById('cam1').naturalWidth,"
                                "fan: document.getElementById('fan').naturalWidth,"
                                "msg: document.getElementById('message').textContent,"
                                "px3d: (typeof view !== 'undefined' && view) ? view.drawnPixels() : -1,"
                                "controls: document.querySelectorAll('#camera-rows button').length})")
            return json.loads(r["result"]["value"])

        call("Page.enable")
        call("Page.navigate", url=rec.url)
        kinds = ("cam0", "cam1", "fan")

        def until(pred, timeout=60):  # polls: a loaded box sends previews late (nice 19), never fails early
            end = time.time() + timeout
            x = None
            while time.time() < end:
                r = call("Runtime.evaluate", returnByValue=True, expression="document.getElementById('probe') ? 1 : 0")
                x = probe() if r.get("result", {}).get("value") == 1 else None  # the page may not be there yet
                if x is not None and pred(x):
                    break
                time.sleep(0.5)
            check(x is not None, "the page never loaded")
            return x

        a = until(lambda x: all(int(x["probe"][k]) > 0 for k in kinds) and int(x["probe"]["lastFrames"]) >= 0)
        time.sleep(3)
        b = until(lambda x: all(int(x["probe"][k]) > int(a["probe"][k]) and int(x["probe"][k + "Distinct"]) >= 2
                                for k in kinds) and int(x["probe"]["lastPings"]) > int(x["probe"]["firstPings"]))
        # The live SLAM (nice 10, skipping pairs while busy) needs a few poses on this machine.
        end = time.time() + 60
        while time.time() < end and int(b["probe"]["slamPoses"]) < 4:
            time.sleep(2)
            b = probe()
        time.sleep(1.5)  # the next push re-renders the view
        b = probe()
        png = os.path.join(OUT, "station.png")
        ch.screenshot(png)
        print(f"station/browser: page state {json.dumps(b)}")
        p, q = a["probe"], b["probe"]
        for k in ("cam0", "cam1", "fan"):
            check(int(q[k]) > int(p[k]) > 0, f"{k}: images did not keep coming ({p[k]} then {q[k]})")
            check(int(q[k + "Distinct"]) >= 2, f"{k}: the images did not change ({q[k + 'Distinct']} distinct)")
            check(int(q.get(k + "Width", 0)) > 0, f"{k}: no image decoded (width {q.get(k + 'Width')})")
        check(int(q["lastFrames"]) > int(q["firstFrames"]) >= 0, f"frame counter did not rise: {q}")
        check(int(q["lastPings"]) > int(q["firstPings"]) >= 0, f"ping counter did not rise: {q}")
        check(b["rec"] == "REC", f"recording state shown as {b['rec']!r}")
        check(b["controls"] >= 7, f"camera controls missing ({b['controls']})")
        check(int(q["slamPoses"]) >= 4 and int(q["slamUpdates"]) >= 2, f"3D view: trajectory of {q['slamPoses']} poses")
        check(q.get("slamHealth") in ("ok", "degraded", "lost"), f"SLAM health not shown: {q.get('slamHealth')!r}")
        check(b["px3d"] > 100, f"the 3D view drew {b['px3d']} pixels (WebGL via three.js)")
        # A control from the page itself: its focus button, out of range, shows the refusal.
        call("Runtime.evaluate", expression="document.getElementById('cam-focus-value').value = 2;"
                                            "document.querySelector('#camera-rows button').click()")
        end = time.time() + 20  # the POST's reply: poll, a loaded box answers late
        c = probe()
        while time.time() < end and not ("focus" in c["msg"].lower() and "outside" in c["msg"].lower()):
            time.sleep(0.2)
            c = probe()
        check("focus" in c["msg"].lower() and "outside" in c["msg"].lower(), f"refusal not shown: {c['msg']!r}")
        print(f"station/browser: ok, screenshot {png}")
    finally:
        ch.close()
        rec.p.terminate()
        code, summary = rec.finish(timeout=60)
    # The SLAM's outputs beside the file, the file itself lossless.
    traj = rec.mov.replace(".mov", ".trajectory.tum")
    poses = [l for l in open(traj) if l.strip() and not l.startswith("#")] if os.path.exists(traj) else []
    check(len(poses) >= 4, f"{traj}: {len(poses)} poses")
    check(os.path.getsize(rec.mov.replace(".mov", ".cloud.ply")) > 100, "no cloud.ply")
    check(summary["finalized"] and min(summary["frames"].values()) == summary["samples_captured"],
          f"the file lost frames while SLAM ran: {summary}")
    log = rec.stderr()
    m = re.search(r"SLAM took (\d+) pair\(s\), skipped (\d+)", log)
    check(m, "the SLAM's counts are not logged")
    print(f"station/browser: SLAM took {m.group(1)} pairs, skipped {m.group(2)}; file {summary['frames']}; "
          f"{len(poses)} poses in {traj}")


def drawn(ch, state, timeout=20):
    """The page state once its 3D view has drawn (> 100 pixels), polled; the last state otherwise."""
    end = time.time() + timeout
    s = ch.eval(state)
    while time.time() < end and s["px3d"] <= 100:
        time.sleep(0.2)
        s = ch.eval(state)
    time.sleep(0.3)  # for the screenshot only: the newest layer's frame
    return ch.eval(state)


def ply_vertices(path):
    """(count, [(x, y, z), ...]) of a binary little-endian PLY's vertices (float/uchar/int properties)."""
    with open(path, "rb") as f:
        data = f.read()
    head, body = data.split(b"end_header\n", 1)
    head = head.decode()
    n = int(re.search(r"element vertex (\d+)", head).group(1))
    props = re.findall(r"property (\w+) (\w+)", head.split("element vertex")[1].split("element")[0])
    fmt = "<" + "".join({"float": "f", "uchar": "B", "int": "i"}[t] for t, _ in props)
    names = [name for _, name in props]
    ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
    size = struct.calcsize(fmt)
    pts = []
    for i in range(n):
        v = struct.unpack_from(fmt, body, i * size)
        pts.append((v[ix], v[iy], v[iz]))
    return n, pts


def test_fuse():
    # --fuse: the pings of the simulated tank (--sim-head-sonar) fused with the live SLAM's poses.
    rec = Recorder("--stereo", "--size", "320x240", "--fps", "15", "--duration", "90", "--slam", "--fuse",
                   "--sim-head-sonar", "--sim-ping-hz", "10")
    p = subprocess.run([os.path.join(BIN, "serdp_recorder"), "--sim", "--fuse", "--ui", "0", "-o",
                        os.path.join(OUT, "x.mov")], capture_output=True, text=True, timeout=30)
    check(p.returncode == 2 and "--slam" in p.stderr, f"--fuse without --slam: {p.returncode} {p.stderr}")
    ch = Chrome()
    state = "JSON.stringify(Object.assign({}, document.getElementById('probe').dataset, {" \
            "info: document.getElementById('fusion-info').textContent," \
            "px3d: (typeof view !== 'undefined' && view) ? view.drawnPixels() : -1," \
            "layer: (typeof view !== 'undefined' && view && view.layers.voxels) ? view.layers.voxels.positions.length / 3 : 0}))"
    try:
        ch.call("Page.enable")
        ch.call("Page.navigate", url=rec.url)
        end, s = time.time() + 120, None
        while time.time() < end:
            s = ch.eval(state, loading=True)
            if s is not None and int(s["fusionUpdates"]) >= 2 and int(s["fusionVoxels"]) > 0 and s["layer"] > 0:
                break
            time.sleep(0.5)
        check(s and int(s["fusionUpdates"]) >= 2 and int(s["fusionVoxels"]) > 0 and s["layer"] > 0,
              f"the page never showed occupied voxels: {s}")
        s = drawn(ch, state)
        check(s["px3d"] > 100, f"the 3D view drew {s['px3d']} pixels")
        png = os.path.join(OUT, "fuse.png")
        ch.screenshot(png)
    finally:
        ch.close()
        st, b = rec.api("POST", "/api/record?action=stop")
        code, summary = rec.finish(timeout=90)
    check(st == 200 and code == 0 and summary["finalized"], f"stop: {st} {code} {summary}")
    check(min(summary["frames"].values()) == summary["samples_captured"], f"the file lost frames: {summary}")
    # The outputs beside the file agree with each other and with the page's last count.
    base = rec.mov[:-4]
    stats = json.load(open(base + ".fusion.json"))
    n, occ = ply_vertices(base + ".occupied.ply")
    check(n == stats["occupied_voxels"] and n > 0, f"occupied.ply {n}, fusion.json {stats['occupied_voxels']}")
    check(n >= int(s["fusionVoxels"]) * 0.5, f"{n} occupied at the end, the page showed {s['fusionVoxels']} earlier")
    live = stats["live"]
    check(live["pings_fused"] >= int(s["fusionPings"]) > 0, f"pings fused live {live['pings_fused']}, page {s['fusionPings']}")
    check(live["pings_taken"] == live["pings_fused"] + live["pings_without_pose"] + live["pings_unparsable"] +
          live["pings_dropped_waiting"], f"the live ping counters do not add up: {live}")
    # The outputs come from the whole file: every ping the file holds, fused or counted, none
    # lost because the live thread could not keep up.
    check(stats["source"] == "file" and "final_pass_error" not in stats, f"the final pass did not run: {stats}")
    check(stats["pings"] == summary["pings"] and stats["pings"] ==
          stats["pings_fused"] + stats["pings_without_pose"] + stats["pings_unparsable"],
          f"final pass: {stats['pings']} pings of the file's {summary['pings']} do not add up: {stats}")
    check(stats["pings_fused"] >= 0.9 * stats["pings"] and stats["pings_fused"] > live["pings_fused"],
          f"final pass fused {stats['pings_fused']} of {stats['pings']} pings, live {live['pings_fused']}")
    check(stats["depth_maps_fused"] > 0, f"no depth map in the final pass: {stats}")
    # Sonar and cameras agree where both looked: most camera surface voxels are also sonar
    # returns (a wrong pose time base or extrinsic separates them).
    by = stats["voxels_occupied"]
    both_share = by["both"] / max(1, by["both"] + by["vision"])
    check(both_share >= 0.3, f"only {both_share:.2f} of the camera surface voxels have sonar returns: {by}")
    check(os.path.getsize(base + ".mesh.ply") > 100, "no mesh.ply")
    lo, hi, v = stats["bounds"][:3], stats["bounds"][3:], stats["voxel_m"]
    check(all(lo[k] - v <= p[k] <= hi[k] + v for p in occ for k in range(3)), "an occupied voxel outside the volume")
    # Where the cameras saw the tank, the sonar did too: the SLAM cloud's points have an occupied
    # voxel within one voxel far more often than points drawn uniformly in the volume (the
    # voxels' fill alone); wrong poses, times or extrinsic bring the two together.
    _, cloud = ply_vertices(base + ".cloud.ply")
    cloud = [p for p in cloud[::max(1, len(cloud) // 5000)] if all(lo[k] <= p[k] <= hi[k] for k in range(3))]
    check(len(cloud) > 100, f"{len(cloud)} SLAM cloud points in the fusion volume")
    cells = {tuple(int(math.floor(x / v)) for x in p) for p in occ}

    def near(points):
        keys = (tuple(int(math.floor(x / v)) for x in p) for p in points)
        return sum(any((k[0] + a, k[1] + b, k[2] + c) in cells for a in (-1, 0, 1) for b in (-1, 0, 1)
                       for c in (-1, 0, 1)) for k in keys) / len(points)

    rnd = random.Random(1)
    uniform = [tuple(rnd.uniform(lo[k], hi[k]) for k in range(3)) for _ in cloud]
    at_cloud, at_random = near(cloud), near(uniform)
    volume = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
    print(f"station/fuse: live {live['pings_fused']} of {live['pings_taken'] + live['pings_skipped']} pings, "
          f"final {stats['pings_fused']} of {stats['pings']} pings and {stats['depth_maps_fused']} depth maps; "
          f"{both_share:.2f} of the camera surface voxels with sonar returns; "
          f"{n} occupied voxels of {v} m in {volume:.2f} m^3; an occupied voxel within one voxel of "
          f"{at_cloud:.2f} of the SLAM cloud's points, of {at_random:.2f} of uniform points; screenshot {png}")
    check(at_cloud >= 0.5 and at_cloud >= 1.5 * at_random,
          f"the occupied voxels are not where the cameras saw surfaces: {at_cloud:.2f} vs {at_random:.2f} uniform")
    # The player shows them beside the file.
    pl = Recorder(cmd=[os.path.join(BIN, "serdp_player"), rec.mov, "--ui", "127.0.0.1:0"])
    try:
        st, b = pl.api("GET", "/api/info")
        check(st == 200 and b["slam"]["voxels_count"] == n and len(b["slam"]["voxels"]) == 3 * n,
              f"the player's /api/info: {st} {b['slam'].get('voxels_count')} voxels, occupied.ply {n}")
    finally:
        pl.p.terminate()
        pl.p.wait(30)
    print("station/fuse: ok")


def nearest(values, t):
    """Index of the value nearest t in sorted values (the earlier one on a tie)."""
    best = 0
    for i, v in enumerate(values):
        if abs(v - t) < abs(values[best] - t):
            best = i
    return best


def test_player():
    # A recording with its live SLAM outputs beside it (rec.trajectory.tum, rec.cloud.ply).
    rec = Recorder("--stereo", "--size", "320x240", "--fps", "15", "--duration", "8", "--slam")
    code, summary = rec.finish(timeout=90)
    check(code == 0 and summary["finalized"], f"recording: {code} {summary}")
    traj = rec.mov.replace(".mov", ".trajectory.tum")
    check(os.path.exists(traj), f"the recorder's --slam wrote no {traj}")
    poses = [[float(x) for x in l.split()] for l in open(traj) if l.strip() and not l.startswith("#")]
    check(len(poses) >= 2, f"{traj}: {len(poses)} poses")
    # The truth, through another code path: the extraction's index of every sample's pts.
    x = os.path.join(OUT, "extract")
    p = subprocess.run([os.path.join(BIN, "serdp_player"), rec.mov, "--extract", x, "-q"], capture_output=True,
                       text=True, timeout=120)
    check(p.returncode == 0, f"extract: {p.returncode} {p.stderr}")
    pts = {"left": [], "right": [], "sonar": []}
    for line in open(os.path.join(x, "index.csv")).readlines()[1:]:
        stream, _, _, t, _ = line.strip().split(",")
        pts[stream].append(round(float(t) * 1e9))
    for k in pts:
        pts[k].sort()
        check(len(pts[k]) >= 10, f"extract: {len(pts[k])} {k} samples")
    duration = max(v[-1] for v in pts.values()) * 1e-9

    # Bad input: one line and the documented code (66 missing input), a bad --ui is usage (2).
    p = subprocess.run([os.path.join(BIN, "serdp_player"), os.path.join(OUT, "missing.mov"), "--ui", "0"],
                       capture_output=True, text=True, timeout=30)
    check(p.returncode == 66, f"missing file: {p.returncode} {p.stderr}")
    p = subprocess.run([os.path.join(BIN, "serdp_player"), rec.mov, "--ui", "host:x"], capture_output=True,
                       text=True, timeout=30)
    check(p.returncode == 2 and "--ui" in p.stderr, f"bad --ui: {p.returncode} {p.stderr}")
    # Not loopback: a token, required.
    pl = Recorder(cmd=[os.path.join(BIN, "serdp_player"), rec.mov, "--ui", "0.0.0.0:0"])
    check(pl.token and len(pl.token) >= 32, f"a non-loopback bind needs a printed token: {pl.url}")
    st, _ = pl.request("GET", "/api/info")
    check(st == 401, f"/api/info without the token: {st}")
    st, _ = pl.request("GET", "/api/info", pl.token)
    check(st == 200, f"/api/info with the token: {st}")
    st, _ = pl.request("GET", "/api/info", pl.token, headers={"Origin": "http://evil.example"})
    check(st == 403, f"cross-origin: {st}")
    pl.p.terminate()
    pl.p.wait(30)
    check(pl.p.returncode == 130, f"SIGTERM: exit {pl.p.returncode}")

    pl = Recorder(cmd=[os.path.join(BIN, "serdp_player"), rec.mov, "--ui", "127.0.0.1:0"])
    st, b = pl.api("GET", "/api/seek?t=x")
    check(st == 400 and "number" in b.get("error", ""), f"bad t: {st} {b}")
    st, b = pl.api("GET", "/api/image?kind=0&index=100000")
    check(st == 400, f"image out of range: {st} {b}")
    ch = Chrome()
    try:
        ch.call("Page.enable")
        ch.call("Page.navigate", url=pl.url)
        state = "JSON.stringify(Object.assign({}, document.getElementById('probe').dataset, {" \
                "w0: document.getElementById('cam0').naturalWidth, w1: document.getElementById('cam1').naturalWidth," \
                "w2: document.getElementById('fan').naturalWidth, msg: document.getElementById('message').textContent," \
                "px3d: (typeof view !== 'undefined' && view) ? view.drawnPixels() : -1}))"

        def wait_for(what, pred, timeout=30):
            end = time.time() + timeout
            while time.time() < end:
                s = ch.eval(state, loading=True)
                if s is not None and pred(s):
                    return s
                time.sleep(0.1)
            fail(f"timed out waiting for {what}; page {s}")

        wait_for("the first frame", lambda s: int(s["shown"]) >= 1)
        # Scrub to t: the page shows, per stream, the sample whose pts is nearest t (times a
        # few ms from any midpoint, so "nearest" is not a tie).
        ts = [0.0, duration]
        for k in range(1, 8):
            ts.append(duration * k / 8)
        checked = 0
        def margin(v, tn):  # how much nearer the nearest is than the next nearest
            d = sorted(abs(u - tn) for u in v)
            return d[1] - d[0] if len(d) > 1 else 1e18

        for t in ts:
            for _ in range(20):
                if min(margin(v, round(t * 1e9)) for v in pts.values()) > 3e6:
                    break
                t = min(duration, t + 0.004) if t < duration else t - 0.004
            tn = round(t * 1e9)
            near = {k: pts[k][nearest(pts[k], tn)] for k in pts}
            ch.call("Runtime.evaluate", expression=f"playerSeek({t!r})")
            s = wait_for(f"the page at t={t}", lambda s: abs(float(s["shownT"]) - t) < 2e-6)
            got = {"left": int(s["pts0"]), "right": int(s["pts1"]), "sonar": int(s["pts2"])}
            check(got == near, f"t={t:.3f}: page shows pts {got}, nearest are {near}")
            check(s["w0"] > 0 and s["w1"] > 0 and s["w2"] > 0, f"t={t:.3f}: an image did not decode {s}")
            checked += 1
        # The pose nearest t is marked.
        t = duration / 2
        ch.call("Runtime.evaluate", expression=f"playerSeek({t!r})")
        s = wait_for("the middle", lambda s: abs(float(s["shownT"]) - t) < 2e-6)
        times = [p[0] for p in poses]
        check(int(s["poses"]) == len(poses), f"3D view: {s['poses']} poses, the file has {len(poses)}")
        with open(rec.mov.replace(".mov", ".cloud.ply"), "rb") as f:
            n = int(re.search(rb"element vertex (\d+)", f.read(4096)).group(1))
        check(int(s["cloudPoints"]) == n and n > 0, f"3D view: {s['cloudPoints']} cloud points, cloud.ply has {n}")
        st, b = pl.api("GET", "/api/info")
        check(0 < b["slam"]["cloud_shown"] <= min(n, 50000) and len(b["slam"]["cloud"]) == 3 * b["slam"]["cloud_shown"],
              f"/api/info: {b['slam']['cloud_shown']} of {n} cloud points sent")
        check(int(s["poseIndex"]) == nearest(times, t), f"pose #{s['poseIndex']} marked, nearest is "
              f"#{nearest(times, t)}")
        s = drawn(ch, state)
        check(s["px3d"] > 100, f"the 3D view drew {s['px3d']} pixels")
        png = os.path.join(OUT, "player.png")
        ch.screenshot(png)
        # Every frame, as fast as it decodes: the left pts steps through the file's frames.
        ch.call("Runtime.evaluate", expression="playerSeek(0); document.getElementById('play-max').click()")
        seen = set()
        end = time.time() + 20
        while time.time() < end:
            s = ch.eval(state)
            seen.add(int(s["pts0"]))
            if s["playing"] == "0" and len(seen) > 5:
                break
            time.sleep(0.05)
        check(len(seen) >= 10 and all(p in pts["left"] for p in seen),
              f"play (every frame): {len(seen)} distinct left frames seen, all in the file: "
              f"{all(p in pts['left'] for p in seen)}; page {s}")
        # 1x and 2x: the time shown runs forward through the file and play stops at the end
        # (how fast is not asserted: a loaded machine shows fewer, later frames, never a backlog).
        played = {}
        for speed in ("1", "2"):
            ch.call("Runtime.evaluate", expression="playerSeek(0)")
            wait_for("t = 0", lambda s: float(s["shownT"]) == 0)
            ch.call("Runtime.evaluate", expression=f"document.getElementById('play-{speed}').click()")
            shown, end = [], time.time() + duration / int(speed) + 60
            while time.time() < end:
                s = ch.eval(state)
                if s["playing"] == speed and float(s["shownT"]) > 0:
                    shown.append(float(s["shownT"]))
                if s["playing"] == "0":
                    break
                time.sleep(0.1)
            check(s["playing"] == "0", f"{speed}x still playing after {duration / int(speed) + 60:.0f} s: page {s}")
            s = wait_for(f"{speed}x to show the end ({duration:.3f} s)", lambda s: abs(float(s["shownT"]) - duration) < 1e-3)
            check(len(set(shown)) >= 3 and shown == sorted(shown),
                  f"{speed}x: the time shown did not run forward: {shown}")
            check(int(s["pts0"]) == pts["left"][-1], f"{speed}x: the end shows left pts {s['pts0']}, last is "
                  f"{pts['left'][-1]}")
            played[speed] = len(set(shown))
        check(s["msg"] == "", f"page message: {s['msg']!r}")
        print(f"station/player: ok, {checked} scrubbed times show the nearest pts of left / right / sonar; "
              f"{len(poses)} poses, every-frame play showed {len(seen)} frames, 1x / 2x {played['1']} / {played['2']} "
              f"distinct times; screenshot {png}")
    finally:
        ch.close()
        pl.p.terminate()
        pl.p.wait(30)


def test_slam_view():
    # A recording, then lsd_slam_cli --realtime --ui on it: the page shows the SLAM growing.
    mov = os.path.join(OUT, "rec.mov")
    p = subprocess.run([os.path.join(BIN, "serdp_recorder"), "--sim", "--stereo", "--size", "320x240", "--fps", "15",
                        "--duration", "12", "-o", mov, "-q"], capture_output=True, text=True, timeout=120)
    check(p.returncode == 0, f"recording: {p.returncode} {p.stderr[-2000:]}")
    cli = os.path.join(BIN, "lsd_slam_cli")
    p = subprocess.run([cli, mov, "-o", os.path.join(OUT, "bad"), "--ui", "host:x"], capture_output=True, text=True,
                       timeout=30)
    check(p.returncode == 2 and "--ui" in p.stderr, f"bad --ui: {p.returncode} {p.stderr}")
    # Not loopback: a printed token, required on the API and the WebSocket.
    pl = Recorder(cmd=[cli, mov, "-o", os.path.join(OUT, "tok"), "--realtime", "-q", "--ui", "0.0.0.0:0"])
    check(pl.token and len(pl.token) >= 32, f"a non-loopback bind needs a printed token: {pl.url}")
    st, _ = pl.request("GET", "/api/status")
    check(st == 401, f"/api/status without the token: {st}")
    st, _ = pl.request("GET", "/", pl.token)
    check(st == 200, f"the page with the token: {st}")
    ws = WebSocket(pl.port, "/ws")
    check(ws.status == 401, f"WebSocket without the token: {ws.status}")
    pl.p.terminate()
    pl.p.wait(60)
    check(pl.p.returncode == 130, f"SIGTERM: exit {pl.p.returncode}")

    out = os.path.join(OUT, "slam")
    ch = Chrome()  # first: on a loaded box it starts slower than a 12 s run lasts
    try:
        run = Recorder(cmd=[cli, mov, "-o", out, "--realtime", "-q", "--ui", "127.0.0.1:0"])
    except SystemExit:
        ch.close()
        raise
    try:
        ch.call("Page.enable")
        ch.call("Page.navigate", url=run.url)
        state = "JSON.stringify(Object.assign({}, document.getElementById('probe').dataset, {" \
                "msg: document.getElementById('message').textContent," \
                "px3d: (typeof view !== 'undefined' && view) ? view.drawnPixels() : -1}))"
        samples = []
        end = time.time() + 90
        while time.time() < end:
            s = ch.eval(state, loading=True)
            if s is not None:
                samples.append(s)
                if s["done"] == "1":
                    break
                if int(s["poses"]) >= 4 and int(s["points"]) > 0 and not os.path.exists(
                        os.path.join(OUT, "slam_live.png")):
                    time.sleep(0.5)
                    ch.screenshot(os.path.join(OUT, "slam_live.png"))
            time.sleep(0.2)
        check(samples and samples[-1]["done"] == "1", f"the page never saw the end: {samples[-1:]}")
        live = [s for s in samples if s["done"] == "0" and int(s["updates"]) > 0]
        check(len({s["poses"] for s in live}) >= 3,
              f"the trajectory did not grow while it ran: {[s['poses'] for s in live]}")
        b = drawn(ch, state)
        png = os.path.join(OUT, "slam.png")
        ch.screenshot(png)
    finally:
        ch.close()
    try:
        run.p.wait(60)
    except subprocess.TimeoutExpired:
        run.p.kill()
        fail("lsd_slam_cli did not exit")
    check(run.p.returncode == 0, f"lsd_slam_cli: exit {run.p.returncode} {run.stderr()[-2000:]}")
    # The page's final state is the run's outputs: every pose, the newest marked, the cloud's size.
    poses = [[float(x) for x in l.split()] for l in open(os.path.join(out, "trajectory.tum"))
             if l.strip() and not l.startswith("#")]
    check(int(b["poses"]) == len(poses) and len(poses) >= 4, f"page {b['poses']} poses, trajectory.tum {len(poses)}")
    mark = [float(v) for v in b["pose"].split(",")]
    check(all(abs(m - v) <= 6e-4 for m, v in zip(mark, poses[-1][1:4])),
          f"marked pose {mark}, newest in trajectory.tum {poses[-1][1:4]}")
    with open(os.path.join(out, "cloud.ply"), "rb") as f:
        head = f.read(4096).split(b"end_header")[0].decode()
    n = int(re.search(r"element vertex (\d+)", head).group(1))
    check(int(b["points"]) == n and n > 0, f"page {b['points']} cloud points, cloud.ply {n}")
    verdict = json.load(open(os.path.join(out, "stats.json")))["health"]["verdict"]
    check(b.get("health") == verdict, f"page health {b.get('health')!r}, stats.json {verdict!r}")
    check(b["px3d"] > 100, f"the 3D view drew {b['px3d']} pixels")
    stats = json.load(open(os.path.join(out, "stats.json")))
    check(int(b["read"]) == stats["frames"], f"page read {b['read']}, stats.json frames {stats['frames']}")
    print(f"station/slam_view: ok, the page followed {len(live)} live updates to {len(poses)} poses and {n} "
          f"points ({stats['frames_processed']} of {stats['frames']} pairs processed); screenshots {png}, "
          f"{os.path.join(OUT, 'slam_live.png')}")


if __name__ == "__main__":
    shutil.rmtree(OUT, ignore_errors=True)
    os.makedirs(OUT)
    {"api": test_api, "security": test_security, "slow_client": test_slow_client, "browser": test_browser,
     "player": test_player, "slam_view": test_slam_view, "fuse": test_fuse}[TEST]()
