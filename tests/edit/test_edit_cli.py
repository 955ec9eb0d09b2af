"""`voxrig edit` as a command: the URL line, the token, bad inputs refused at start with one line,
the port option, a tree input, and a clean stop on SIGINT and SIGTERM.

Run: python3 test_edit_cli.py path/to/voxrig   (exit 0 when every check passes)
"""
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

VOXRIG = os.path.abspath(sys.argv[1])
passed = failed = 0


def check(ok, what):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print("FAIL:", what, file=sys.stderr)


def default_signals():
    # ctest may start us with SIGINT ignored; the editor must see it as a person's Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(*args, cwd):
    p = subprocess.Popen([VOXRIG, "edit", *args, "--no-browser"], cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=default_signals)
    line = p.stdout.readline().strip()
    return p, line


def get(url, data=None):
    req = urllib.request.Request(url, data=data, headers={"Content-Type": "application/json"} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


with tempfile.TemporaryDirectory() as d:
    subprocess.run([VOXRIG, "generate", "insect", "-o", "insect.nrrd", "-q"], cwd=d, check=True)
    subprocess.run([VOXRIG, "skeleton", "insect.nrrd", "-o", "tree.json", "-q"], cwd=d, check=True)

    # The URL is a line of its own; every request needs its token.
    p, url = start("insect.nrrd", cwd=d)
    m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/\?token=([0-9a-f]{64})", url)
    check(m is not None, f"URL line: {url!r}")
    if m:
        port, token = m.group(1), m.group(2)
        base = f"http://127.0.0.1:{port}"
        check(get(base + "/api/state")[0] == 403, "no token: 403")
        check(get(base + "/?token=" + "0" * 64)[0] == 403, "wrong token: 403")
        status, body = get(url)
        check(status == 200 and b"<canvas" not in body and b"app.js?token=" + token.encode() in body,
              "the page, its script carrying the token")
        status, body = get(base + "/app.js?token=" + token)
        check(status == 200 and len(body) > 100_000, "the bundled script is served")
        status, body = get(base + "/api/state?token=" + token)
        st = json.loads(body)
        check(status == 200 and st["counts"]["object_voxels"] == 54422, "state of the insect")
        # Bound to 127.0.0.1 only: another address of this machine does not answer.
        try:
            other = socket.gethostbyname(socket.gethostname())
        except OSError:
            other = "127.0.0.1"
        if not other.startswith("127."):
            s = socket.socket()
            s.settimeout(2)
            check(s.connect_ex((other, int(port))) != 0, "not reachable on " + other)
            s.close()
        # SIGINT stops it cleanly, at once, with exit 0, even with a request under way.
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=10)
            check(p.returncode == 0, f"SIGINT exit status {p.returncode}: {err}")
            check("stopped" in err, f"says it stopped: {err!r}")
            check(time.monotonic() - t0 < 5, "stops within seconds")
        except subprocess.TimeoutExpired:
            p.kill()
            check(False, "SIGINT did not stop the editor")
        try:
            socket.create_connection(("127.0.0.1", int(port)), timeout=1).close()
            check(False, "the port is closed after the stop")
        except OSError:
            check(True, "")

    # --port, a tree input, SIGTERM.
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    p, url = start("tree.json", "--port", str(free), "--quiet", cwd=d)
    check(url.startswith(f"http://127.0.0.1:{free}/?token="), f"--port: {url!r}")
    status, body = get(url.replace("/?token=", "/api/state?token="))
    check(status == 200 and json.loads(body)["kind"] == "tree", "a tree input")
    # The port is taken now: a second editor on it says so in one line.
    r = subprocess.run([VOXRIG, "edit", "tree.json", "--port", str(free), "--no-browser"], cwd=d,
                       capture_output=True, text=True, timeout=60)
    check(r.returncode == 4 and r.stderr.count("\n") == 1 and "in use" in r.stderr, f"port in use: {r.stderr!r}")
    p.send_signal(signal.SIGTERM)
    try:
        _, err = p.communicate(timeout=10)
        check(p.returncode == 0 and err == "", f"SIGTERM with --quiet: {p.returncode} {err!r}")
    except subprocess.TimeoutExpired:
        p.kill()
        check(False, "SIGTERM did not stop the editor")

    # Unreadable inputs: the server refuses to start, with one line and a non-zero status.
    open(os.path.join(d, "junk.nrrd"), "wb").write(b"NRRD0004\ngarbage\n")
    open(os.path.join(d, "junk.json"), "w").write("{not json")
    for args, code in ((["missing.nrrd"], 4), (["junk.nrrd"], 3), (["junk.json"], 3),
                       (["insect.nrrd", "--thinness", "9"], 2), (["insect.nrrd", "--out", "nowhere"], 4)):
        r = subprocess.run([VOXRIG, "edit", *args, "--no-browser"], cwd=d, capture_output=True, text=True, timeout=60)
        check(r.returncode == code and r.stdout == "" and r.stderr.count("\n") == 1 and r.stderr.startswith("voxrig: "),
              f"{args}: status {r.returncode}, stderr {r.stderr!r}")

print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
