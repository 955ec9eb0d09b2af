#!/usr/bin/env bash
# test_install.sh BUILD PYTHON: installs the build into a fresh prefix and imports voxrig from its
# site-packages alone (no build tree on any path), then skeletonises a small cube with it.
set -euo pipefail
build=$1 python=$2
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
site=$("$python" -c "import sysconfig; print(sysconfig.get_path('purelib', 'posix_prefix', {'base': '$prefix'}))")
[[ -f $site/voxrig/__init__.py && -f $site/voxrig/__init__.pyi ]] || { echo "FAIL: no package in $site"; exit 1; }
cd "$prefix"
PYTHONPATH=$site "$python" - <<'PY'
import numpy as np, voxrig, os
assert voxrig.__file__.startswith(os.getcwd()), voxrig.__file__
t = voxrig.skeleton(np.pad(np.ones((9, 9, 9), bool), 2))
assert len(t) > 0 and np.array_equal(t.regrow(ball="chamfer").array.shape, (13, 13, 13))
print("installed voxrig:", voxrig.__file__, len(t), "nodes")
PY
