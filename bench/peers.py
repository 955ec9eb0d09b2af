"""What the side-by-side scripts share (bench/compare_peers.py, bench/compare_labels.py): the
peers built from their sources into a scratch folder, and a raw uint8 NRRD written by hand."""
import os
import subprocess

import numpy as np


def build(peers_dir, scratch):
    """Builds the peers' drivers from DIR (its build.sh) into SCRATCH/peers; returns that folder."""
    out = os.path.join(scratch, "peers")
    subprocess.run(["bash", os.path.join(peers_dir, "build.sh"), out], check=True, capture_output=True)
    return out


def nrrd_u8(path, a, spacing=(1, 1, 1)):
    """Array a [z, y, x] as an attached raw uint8 NRRD with the given spacing."""
    h = (f"NRRD0004\ntype: uint8\ndimension: 3\nsizes: {a.shape[2]} {a.shape[1]} {a.shape[0]}\n"
         f"space: left-posterior-superior\nspace directions: ({spacing[0]},0,0) (0,{spacing[1]},0) (0,0,{spacing[2]})\n"
         "encoding: raw\n\n")
    with open(path, "wb") as f:
        f.write(h.encode() + np.ascontiguousarray(a, np.uint8).tobytes())
