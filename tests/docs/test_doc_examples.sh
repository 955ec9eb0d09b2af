#!/usr/bin/env bash
# Runs every example in README.md and docs/*.md, so that no document shows a command or a file
# that does not work. Conventions in the Markdown:
#   ```sh    blocks are run, in order, one folder per document ('voxrig' and 'build/voxrig' are
#            the binary under test; D= points at the Debian scans that scripts/setup.sh --test
#            fetches). A block that runs scripts/setup.sh is the README's set-up, which .ci/run
#            itself executes; it is not run twice.
#   <!-- file: NAME --> before a ```json block saves the block as NAME for the sh blocks after it.
#   ```python blocks are run after a document's sh blocks, all of a document's in one Python
#            process (a notebook: later blocks see what earlier ones made), with the module the
#            binary under test was built with (PYTHONPATH=<its folder>/python); a build without
#            the module (-DVOXRIG_PYTHON=OFF, the sanitizer build) runs them nowhere and says so.
#   <!-- run: blender --> before a ```python block runs it in Debian's headless Blender instead,
#            after the document's sh blocks, all of a document's in one Blender process with a
#            fresh profile (HOME in the document's folder) and bpy imported.
#   ```text  blocks are synopses (placeholders in capitals) and are not run.
# A document whose ```json block has no file marker fails: every example must be used.
set -u
VOXRIG=$(realpath "$1")
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
source "$ROOT/tests/testlib.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

/usr/bin/python3 - "$ROOT" "$work" <<'PY'
import os, re, sys
root, work = sys.argv[1], sys.argv[2]
docs = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(root, "docs")) if f.endswith(".md"))
for doc in docs:
    text = open(os.path.join(root, doc)).read()
    d = os.path.join(work, doc.replace("/", "_"))
    os.makedirs(d)
    script, pending, n, python, blender = [], None, 0, [], []
    for m in re.finditer(r"(<!-- (file|run): (\S+) -->\n)?```(\w*)\n(.*?)```", text, re.S):
        marker, name, lang, body = m.group(2), m.group(3), m.group(4), m.group(5)
        if marker == "run":
            if name != "blender" or lang != "python":
                sys.exit(f"{doc}: '<!-- run: {name} -->' goes before a python block, and only 'blender' is known")
            blender.append(f"print('--- {doc} blender example {len(blender) + 1}')\n" + body)
            continue
        if marker != "file":
            name = None
        if lang == "json":
            if not name:
                sys.exit(f"{doc}: a json block without a <!-- file: NAME --> marker")
            open(os.path.join(d, name), "w").write(body)
        elif lang == "sh":
            if "scripts/setup.sh" in body:
                continue
            n += 1
            script.append(f"echo '--- {doc} example {n}'")
            for line in body.splitlines():
                line = re.sub(r"^D=tests/data/debian", f"D={root}/tests/data/debian", line)
                line = re.sub(r"(^|[;&|(]\s*|\bdo\s+|\bthen\s+)(build/)?voxrig ", r'\1"$VOXRIG" ', line)
                script.append(line)
        elif lang == "python":
            python.append(f"print('--- {doc} python example {len(python) + 1}')\n" + body)
        elif lang not in ("text", ""):
            sys.exit(f"{doc}: unknown block language '{lang}'")
        elif lang == "":
            sys.exit(f"{doc}: an untagged code block (tag it sh, json or text)")
    if python:
        # A build without the module (the sanitizer build) runs the sh blocks only, and says so.
        open(os.path.join(d, "walk.py"), "w").write("\n".join(python))
        script.append('if [[ -f "$(dirname "$VOXRIG")/python/voxrig/__init__.py" ]]; then '
                      'PYTHONPATH="$(dirname "$VOXRIG")/python" /usr/bin/python3 walk.py; '
                      'else echo "python examples not run: this build has no Python module" >&2; fi')
    if blender:
        open(os.path.join(d, "blender_walk.py"), "w").write("import bpy\n" + "\n".join(blender))
        script.append('HOME="$PWD/home" blender -b --factory-startup --python-exit-code 1 --python blender_walk.py')
    if script:
        open(os.path.join(d, "run.sh"), "w").write("set -euo pipefail\n" + "\n".join(script) + "\n")
PY
[[ $? -eq 0 ]] || { echo "FAIL: could not extract the examples"; exit 1; }

for d in "$work"/*/; do
  [[ -f "$d/run.sh" ]] || continue
  name=$(basename "$d")
  if (cd "$d" && VOXRIG="$VOXRIG" bash run.sh >log.txt 2>&1); then
    ok
  else
    bad "the examples of ${name/_//} fail:"
    tail -n 15 "$d/log.txt"
  fi
done
echo "doc_examples: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
