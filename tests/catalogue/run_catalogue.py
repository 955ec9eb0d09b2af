"""Runs the bad-input catalogue (bad_inputs.tsv, plus the generated JSON field rows).

usage: run_catalogue.py VOXRIG   (exit 0 when every case behaves as listed; prints the count)
"""
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

VOXRIG = os.path.abspath(sys.argv[1])
HERE = os.path.dirname(os.path.abspath(__file__))
work = tempfile.mkdtemp()
subprocess.run([sys.executable, os.path.join(HERE, "make_bad_inputs.py"), VOXRIG, work], check=True)
shutil.copytree(os.path.join(HERE, "found"), os.path.join(work, "found"))
# Each found DICOM file alone in a series folder, found_<name>/, as a reader meets it.
for name in sorted(os.listdir(os.path.join(HERE, "found"))):
    if name.endswith(".dcm"):
        folder = os.path.join(work, "found_" + name[:-4])
        os.makedirs(folder)
        shutil.copy(os.path.join(HERE, "found", name), folder)

cases, not_run = [], []
for line in open(os.path.join(HERE, "bad_inputs.tsv")):
    if line.startswith("#") or not line.strip():
        continue
    cols = line.rstrip("\n").split("\t")
    name, code, frag, cmd = cols[:4]
    if len(cols) > 4 and cols[4].startswith("not-under-asan") and os.environ.get("VOXRIG_CATALOGUE_ASAN"):
        not_run.append(f"{name} ({cols[4].split(':', 1)[1].strip()})")
        continue
    cases.append((name, int(code), frag, cmd))
# Generated: every required field missing and wrongly typed, for every command that reads it.
readers = {
    "tree": ["voxrig reconstruct {f} -o out.nrrd", "voxrig joints {f}", "voxrig pose {f} --pose pose.json -o out.json",
             "voxrig animate {f} --anim anim.json -o frames_bad", "voxrig export {f} -o out.bvh",
             "voxrig render ell.nrrd --skeleton {f} -o out.png --size 32x32"],
    "pose": ["voxrig pose tree.json --pose {f} -o out.json"],
    "anim": ["voxrig animate tree.json --anim {f} -o frames_bad", "voxrig export tree.json --anim {f} -o out.glb"],
}
for line in open(os.path.join(work, "json_fields.tsv")):
    kind, field, leaf = line.rstrip("\n").split("\t")
    for how in ("missing", "badtype"):
        f = f"{kind}_{how}_{field}.json"
        for cmd in readers[kind]:
            cases.append((f"{kind} {field} {how}: {cmd.split()[1]}", 3, leaf if not leaf.isdigit() else "", cmd.format(f=f)))


def limit_memory():
    # 8 GiB of address space: a refused claim must be refused, not allocated and paged.
    if not os.environ.get("VOXRIG_CATALOGUE_ASAN"):
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))


failed = 0
for name, code, frag, cmd in cases:
    for f in os.listdir(work):
        if f.startswith(("out", "frames_bad")) and not f.startswith("out_full"):
            p = os.path.join(work, f)
            shutil.rmtree(p) if os.path.isdir(p) else os.remove(p)
    args = cmd.split()
    args[0] = VOXRIG
    t = time.monotonic()
    try:
        r = subprocess.run(args, cwd=work, capture_output=True, text=True, timeout=30, preexec_fn=limit_memory)
    except subprocess.TimeoutExpired:
        failed += 1
        print(f"FAIL: {name}: still running after 30 s: {cmd}", file=sys.stderr)
        continue
    err = r.stderr.strip()
    problems = []
    if r.returncode != code:
        problems.append(f"exit {r.returncode}, want {code}")
    if code != 0:
        if len(err.splitlines()) != 1:
            problems.append(f"error is not one line: {err[:300]!r}")
        if frag.lower() not in err.lower():
            problems.append(f"error lacks {frag!r}: {err[:300]!r}")
        left = [f for f in os.listdir(work) if f.startswith(("out", "frames_bad", ".voxrig-")) and not f.startswith("out_full")]
        if left:
            problems.append(f"left {left}")
    if problems:
        failed += 1
        print(f"FAIL: {name}: {cmd}: " + "; ".join(problems), file=sys.stderr)
shutil.rmtree(work, ignore_errors=True)
print(f"catalogue: {len(cases) - failed} of {len(cases)} cases behave as listed")
for n in not_run:
    print(f"not run in this sanitizer build: {n}")
sys.exit(1 if failed else 0)
