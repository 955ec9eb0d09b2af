"""Ctrl-C and SIGTERM during long commands: the command stops within a second, exits 130,
removes what it staged and leaves every earlier output byte for byte as it was.

Run: python3 test_interrupt.py path/to/voxrig   (exit 0 when every check passes)
"""
import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import time

VOXRIG = os.path.abspath(sys.argv[1])
passed = failed = 0
slowest = 0.0


def check(ok, what):
    global passed, failed
    if ok:
        passed += 1
    else:
        failed += 1
        print("FAIL:", what, file=sys.stderr)


def run(*args):
    subprocess.run([VOXRIG, *args, "-q"], check=True, stdout=subprocess.DEVNULL)


def digest(path):
    """Hash of a file, or of a folder's files (names and bytes)."""
    h = hashlib.sha256()
    if os.path.isdir(path):
        for n in sorted(os.listdir(path)):
            h.update(n.encode())
            h.update(digest(os.path.join(path, n)).encode())
    else:
        h.update(open(path, "rb").read())
    return h.hexdigest()


def staged_leftovers(folder):
    out = []
    for root, dirs, files in os.walk(folder):
        out += [os.path.join(root, n) for n in dirs + files if n.startswith(".voxrig-")]
    return out


def writing(pid):
    """True once process PID has begun to write an output (its staging in this folder exists)."""
    return any(n.startswith(f".voxrig-tmp-{pid}-") for n in os.listdir("."))


def interrupt(name, args, sig, protected, after=1.5, when_writing=False):
    """Starts voxrig ARGS, sends SIG after `after` seconds, checks the exit and the files.
    when_writing: send it `after` seconds after the process has begun to write its output instead
    (for jobs of well under a second, whose start alone takes longer on a loaded machine)."""
    before = {p: digest(p) for p in protected}
    p = subprocess.Popen([VOXRIG, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if when_writing:
        deadline = time.monotonic() + 10
        while p.poll() is None and not writing(p.pid) and time.monotonic() < deadline:
            time.sleep(0.002)
    time.sleep(after)
    check(p.poll() is None, f"{name}: finished before the signal (make the job longer)")
    sent = time.monotonic()
    p.send_signal(sig)
    try:
        p.wait(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
    took = time.monotonic() - sent
    global slowest
    slowest = max(slowest, took)
    err = p.stderr.read().decode()
    check(p.returncode == 130, f"{name}: exit {p.returncode}, want 130 ({err.strip()})")
    check(took < 1.0, f"{name}: took {took:.2f} s to stop after {signal.Signals(sig).name}")
    check(err.strip() == "voxrig: error: interrupted", f"{name}: stderr {err!r}")
    check(not staged_leftovers("."), f"{name}: left {staged_leftovers('.')}")
    for path, d in before.items():
        check(os.path.exists(path) and digest(path) == d, f"{name}: {path} changed")


os.chdir(tempfile.mkdtemp())
run("generate", "insect", "-o", "insect.nrrd")
run("skeleton", "insect.nrrd", "-o", "tree.json")
joints = subprocess.run([VOXRIG, "joints", "tree.json", "--json"], check=True, capture_output=True, text=True).stdout
import json

leg = [j["name"] for j in json.loads(joints)["joints"] if j["kind"] == "bend"][0]


def animation(path, seconds):
    json.dump({"format": "voxrig-animation", "version": 1, "fps": 24,
               "keyframes": [{"time": 0, "pose": {}},
                             {"time": seconds, "pose": {"rotations": [{"joint": leg, "axis": [1, 0, 0], "angle": 60}]}}]},
              open(path, "w"))


# Earlier outputs a second run must leave alone when interrupted.
animation("short.json", 0.1)
run("animate", "tree.json", "--anim", "short.json", "-o", "frames")
run("render", "insect.nrrd", "--turntable", "4", "--size", "64x64", "-o", "spin.mp4")
animation("long.json", 60)  # 1441 frames: minutes of work
for sig in (signal.SIGINT, signal.SIGTERM):
    interrupt(f"animate ({signal.Signals(sig).name})", ["animate", "tree.json", "--anim", "long.json", "-o", "frames"], sig,
              ["frames", "insect.nrrd", "tree.json"])
    interrupt(f"animate --render ({signal.Signals(sig).name})",
              ["animate", "tree.json", "--anim", "long.json", "-o", "frames", "--render", "spin.mp4", "--size", "128x128"], sig,
              ["frames", "spin.mp4"])
    interrupt(f"turntable ({signal.Signals(sig).name})",
              ["render", "insect.nrrd", "--turntable", "2000", "--size", "512x512", "-o", "spin.mp4"], sig, ["spin.mp4"])
    interrupt(f"fresh folder ({signal.Signals(sig).name})", ["animate", "tree.json", "--anim", "long.json", "-o", "new_frames"],
              sig, [])
    check(not os.path.exists("new_frames"), "an interrupted animate left the folder it created")

# convert and decompress ran on for 84 s after Ctrl-C (ITK writing a 512 MB volume checks
# nothing), exited 0 and replaced the output. The watchdog now ends them within a second.
run("generate", "phantom", "-o", "phantom.nrrd")
run("convert", "phantom.nrrd", "-o", "phantom.nii.gz")  # the earlier output (a few seconds of gzip)
subprocess.run(["/usr/bin/python3", "-c", """
import numpy as np, sys
sys.path.insert(0, sys.argv[1])
import voxrig
z, y, x = np.ogrid[:400, :512, :512]
voxrig.write("ball.nrrd", (((x - 256) ** 2 + (y - 256) ** 2 + ((z - 200) * 1.2) ** 2) < 190 ** 2).astype(np.uint8))
""", os.path.join(os.path.dirname(VOXRIG), "python")], check=True)
run("compress", "ball.nrrd", "--lossless", "-o", "ball.vxs")
run("decompress", "ball.vxs", "-o", "ball.nii.gz")
for sig in (signal.SIGINT, signal.SIGTERM):
    # About 0.75 s in all on a fast machine, nearly all of it ITK's gzip write.
    interrupt(f"convert ({signal.Signals(sig).name})", ["convert", "phantom.nrrd", "-o", "phantom.nii.gz"], sig,
              ["phantom.nii.gz", "phantom.nrrd"], after=0.2, when_writing=True)
    # The whole decompress takes about 0.55 s on a fast machine (0.03 s decoding, then ITK's gzip
    # write) and its start alone can take 0.3 s on a loaded one (a fixed delay was either after
    # the end or before the handlers), so the signal comes 0.1 s into the write.
    interrupt(f"decompress ({signal.Signals(sig).name})", ["decompress", "ball.vxs", "-o", "ball.nii.gz"], sig,
              ["ball.nii.gz", "ball.vxs"], after=0.1, when_writing=True)

# kill -9 left .voxrig-tmp-PID-0/ and .voxrig-frames-PID/ behind for good: the next command that
# writes into the folder removes the staging of processes that are gone.
p = subprocess.Popen([VOXRIG, "convert", "phantom.nrrd", "-o", "killed.nii.gz"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
deadline = time.monotonic() + 10
while p.poll() is None and not writing(p.pid) and time.monotonic() < deadline:
    time.sleep(0.002)
time.sleep(0.2)  # into the write (the whole convert takes about 0.75 s on a fast machine)
p.kill()
p.wait()
os.makedirs(f".voxrig-frames-{p.pid}", exist_ok=True)  # as animate leaves it
check(bool(staged_leftovers(".")), "kill -9 left no staging to clean (make the job longer)")
run("generate", "insect", "-o", "after_kill.nrrd")
check(not staged_leftovers("."), f"stale staging of a dead process stayed: {staged_leftovers('.')}")
check(not os.path.exists("killed.nii.gz"), "a killed convert left its output")

print(f"interrupt: {passed} passed, {failed} failed; the slowest stop took {slowest:.3f} s")
sys.exit(1 if failed else 0)
