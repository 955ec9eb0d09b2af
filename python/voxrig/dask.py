"""voxrig.dask: exact distance transforms, skeleton trees and animations of volumes held in chunks.

The same results as the in-memory calls of :mod:`voxrig`, voxel for voxel and node for node, for a
``dask.array.Array`` of any regular or irregular chunking, computed on whatever Dask scheduler is
active (a ``distributed.Client`` when one is connected, else Dask's local threads).

Conventions are voxrig's: arrays are indexed ``[z, y, x]`` (x fastest); geometry is given x first
(``spacing=(sx, sy, sz)`` in mm, ``origin``, ``direction``), as keywords or a
:class:`voxrig.Geometry`.

How each result stays exact across chunks (``docs/scale.md`` has the costs):

* :func:`distance` with ``metric="euclidean"``: the exact EDT is separable. Passes x and y run on slabs
  of whole xy-planes and leave each voxel's integer steps (dx, dy) in 4 bytes; each task of pass z
  reads whole z columns of them from the slabs' pieces, and rebuilds every squared distance by the
  in-memory transform's own expression, so every value is the floating-point number the in-memory
  EDT stores. (Planes too large for ``block_bytes`` take three passes over the float64 field.)
* ``metric="chamfer"``: the chamfer DT is the cheapest mask path from the background. Round one is
  each block's own DT; every later round relaxes a block against a one-voxel halo built from its 26
  neighbours' shells (their faces), until a round changes no shell. Rounds: about (largest radius
  in voxels) / (block width) + 2.
* :func:`skeleton`: the thinness test (and the <3,4,5> maximal-ball test) reads 26 neighbours, so it
  runs block by block on the exact DT with a one-voxel halo; the skeletal voxels (a few per cent of
  the object) are gathered and the exact minimum spanning tree is built on the client.
* :func:`animate` and :func:`render_frames`: one task a frame on the workers, written into a staging
  folder (each file complete or absent) and moved in when every frame is done.
"""

from __future__ import annotations

import math as _math
import os as _os
import shutil as _shutil
import uuid as _uuid

import numpy as _np

import dask as _dask
import dask.array as _da

from . import Geometry, InvalidArgument, InvalidData, IoError, Tree, _geometry, _label_options, _voxrig

__all__ = ["distance", "skeleton", "skeleton_labels", "animate", "render_frames", "from_zarr", "to_zarr", "last_run"]

#: Largest block (bytes) a pass of the Euclidean DT may hold; slabs above it are split.
BLOCK_BYTES = 256 * 2**20

#: The chamfer rounds relax blocks of at least this many voxels a side: an axis chunked finer is
#: rechunked to it for the rounds (and the result back). Dask spends milliseconds a task (about 4 ms
#: of wall time for each of a round's tasks on two shared cores), and a round is a trip to the client:
#: a 256^3 block (33 MB of uint16) takes about 30 ms to relax, and 256 voxels a side usually need
#: two rounds where 128 need four (512^3 in 128^3 chunks: 2.6-3.1 s with 128, 1.1-1.9 s with 256).
#: ``relax_edge=None`` relaxes the input's own chunks.
RELAX_EDGE = 256

#: What the last distance() or skeleton() call did: the passes or rounds it ran.
last_run: dict = {}


# ---- inputs ------------------------------------------------------------------------------------


def _check_array(x):
    if not isinstance(x, _da.Array):
        raise TypeError(f"expected a dask.array.Array, not {type(x).__name__}"
                        " (for a NumPy array, call voxrig.distance or voxrig.skeleton)")
    if x.ndim != 3:
        raise InvalidArgument(f"expected a 3-D array indexed [z, y, x], not a {x.ndim}-D one")
    for axis, c in zip("zyx", x.chunks):
        if any(_math.isnan(n) for n in c):
            raise InvalidArgument(f"the array's chunk sizes along {axis} are unknown (after boolean indexing?);"
                                  " call x.compute_chunk_sizes() first")
        if any(n == 0 for n in c):
            raise InvalidArgument(f"the array has empty chunks along {axis}; rechunk it (x.rechunk(...)) first")
    if any(n <= 0 for n in x.shape):
        raise InvalidArgument("the array's shape must be positive on every axis")
    kind = x.dtype.kind
    if kind not in "biuf" or x.dtype.itemsize > 8:
        raise TypeError(f"unsupported dtype {x.dtype}: voxrig's volumes hold bool, integer or float voxels")
    if x.dtype.itemsize > 1 and x.dtype.byteorder == ">":
        raise TypeError(f"the array is big-endian (dtype {x.dtype}); use x.astype(x.dtype.newbyteorder('='))")


def _spacing(spacing):
    if spacing is None:
        return (1.0, 1.0, 1.0)
    try:
        s = tuple(float(v) for v in spacing)
    except TypeError:
        raise InvalidArgument("spacing must have 3 values (x, y, z)") from None
    if len(s) != 3:
        raise InvalidArgument(f"spacing must have 3 values (x, y, z), not {len(s)}")
    for v in s:
        if not (v > 0) or not _math.isfinite(v):
            raise InvalidArgument(f"spacing must be positive and finite (mm), not {v}")
    return s


def _mask(x, threshold, label):
    """The object as a Dask array whose non-zero voxels are the object, by voxrig's rules (> 0,
    >= threshold, == label; compared in double precision, as voxrig compares): a bool or uint8 array
    as it is (no task a block), any other a uint8 0/1 one. The block functions read it through _u8."""
    if threshold is not None and label is not None:
        raise InvalidArgument("give threshold or label, not both")
    if threshold is None and label is None:
        if x.dtype.kind == "b" or x.dtype == _np.uint8:
            return x
        return (x > 0).astype(_np.uint8)
    wide = x.astype(_np.float64) if x.dtype.kind == "f" or x.dtype.itemsize >= 8 else x
    m = wide >= float(threshold) if threshold is not None else wide == float(label)
    return m.astype(_np.uint8)


def _dims(x):
    nz, ny, nx = x.shape
    return (int(nx), int(ny), int(nz))


# ---- the Euclidean DT: separable passes ----------------------------------------------------------------


def _edt(mask, spacing, block_bytes, squared):
    """The exact EDT of a mask (_mask), in z-column chunks: float32 mm, or (squared) the float64
    squared field the skeleton's test reads. Passes x and y run on slabs of whole xy-planes and
    leave each voxel's integer steps (dx, dy) in 4 bytes, which move to the z columns of pass z."""
    s2 = [s * s for s in spacing]
    nz, ny, nx = mask.shape
    cz, cy, cx = mask.chunks
    plane = 5 * nx * ny  # a slab's mask and codes, a plane
    if plane <= block_bytes and nx <= 65533 and ny <= 65533:
        rows = block_bytes // plane
        m = mask.rechunk((cz if max(cz) <= rows else rows, -1, -1))
        codes = m.map_blocks(_codes_xy, s2, dtype=_np.uint32)
        item = 8 if squared else 4
        # The z columns keep the input's (y, x) chunks where they fit block_bytes, so that the result
        # goes back to the input's chunks by splitting alone. Each column's task reads its pieces of
        # the slabs as they are (views where they are local): no concatenated copy of the steps.
        cols = max(1, block_bytes // ((4 + item) * nz))
        ycuts = cy if max(cy) * max(cx) <= cols else _cuts(ny, max(1, cols // max(cx)))
        slabs = codes.to_delayed().ravel().tolist()
        ys, xs = _np.cumsum((0,) + tuple(ycuts)), _np.cumsum((0,) + tuple(cx))
        dtype = _np.float64 if squared else _np.float32
        rows = []
        for j in range(len(ycuts)):
            row = []
            for i in range(len(cx)):
                y, x = slice(int(ys[j]), int(ys[j + 1])), slice(int(xs[i]), int(xs[i + 1]))
                pieces = [_dask.delayed(_piece, pure=True)(sl, y, x) for sl in slabs]
                col = _dask.delayed(_z_from_codes, pure=True)(s2, squared, *pieces)
                row.append(_da.from_delayed(col, (nz, y.stop - y.start, x.stop - x.start), dtype))
            rows.append(row)
        return _da.block([rows]), {"metric": "euclidean", "passes": 2, "rechunks": 2}
    # A plane too large for one block (or lines too long for 16-bit steps): the squared field
    # (8 bytes a voxel) through three passes.
    m = mask.rechunk((cz, cy, -1))
    d = m.map_blocks(_pass_x, s2[0], dtype=_np.float64)
    d = d.rechunk((cz, -1, cx))
    d = d.map_blocks(_pass_line, 1, s2[1], dtype=_np.float64)
    rows = max(1, block_bytes // (8 * nz))
    d = d.rechunk((-1, cy if max(cy) * max(cx) <= rows else max(1, rows // max(cx)), cx))
    d = d.map_blocks(_pass_line, 2, s2[2], dtype=_np.float64)
    if not squared:
        d = d.map_blocks(_finish, dtype=_np.float32)
    return d, {"metric": "euclidean", "passes": 3, "rechunks": 3}


# The block functions the workers run. Module-level Python functions, because Dask pickles its tasks
# and a native (pybind11) function does not pickle; blocks arrive as views, hence the copies to C order.
def _u8(mask):
    """A mask block (bool or uint8, non-zero = object) as the C-contiguous uint8 array the library reads."""
    b = _np.ascontiguousarray(mask)
    return b.view(_np.uint8) if b.dtype == _np.bool_ else b


def _codes_xy(block, s2):
    return _voxrig._edt_codes_xy(_u8(block), s2)


def _piece(slab, y, x):
    """A z column's piece of a slab of steps: a view (distributed copies it only to send it)."""
    return slab[:, y, x]


def _z_from_codes(s2, squared, *pieces):
    return _voxrig._edt_z_from_codes(pieces, s2, squared)


def _cuts(n, width):
    """[0, n) in chunks of `width`, the last shorter."""
    return (width,) * (n // width) + ((n % width,) if n % width else ())


def _pass_x(block, s2x):
    return _voxrig._edt_pass_x(_u8(block), s2x)


def _pass_line(block, axis, s2):
    return _voxrig._edt_pass_line(_np.ascontiguousarray(block), axis, s2)


def _finish(block):
    return _voxrig._edt_finish(_np.ascontiguousarray(block))


# ---- the chamfer DT: rounds of halo exchange -----------------------------------------------------------


def _weights(spacing):
    return _voxrig._chamfer_weights(list(spacing))


# The 26 directions to a block's neighbours, (dz, dy, dx) in raster order: the order of the shells
# the block functions take (core/block_halo.hpp).
_DIRS = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)]


def _shell(values):
    return _voxrig._shell(_np.ascontiguousarray(values))


def _start_block(mask, at_grid_edge, weights):
    """Round one: the block's chamfer DT from its own mask, (values, shell, object box or None)."""
    return _voxrig._chamfer_start(_u8(mask), at_grid_edge, weights)


def _round_block(values, weights, neighbour_dims, *shells):
    """A later round: the block relaxed against its neighbours' shells, (values, shell, whether the
    shell changed); an unchanged block is handed back as it came, without a copy."""
    return _voxrig._chamfer_round(values, weights, neighbour_dims, shells)


class _Blocks:
    """A chunked array as one Delayed per block (values) and per block shell, for tasks that need a
    block with its one-voxel halo: a task fetches the 26 neighbours' shells, never their values."""

    def __init__(self, chunks, values, shells=None):
        self.chunks = chunks
        self.shape = tuple(len(c) for c in chunks)
        self.values = values  # dict (iz, iy, ix) -> Delayed
        self.shells = shells if shells is not None else {
            k: _dask.delayed(_shell, pure=True)(v) for k, v in values.items()}

    @staticmethod
    def of(array):
        d = array.to_delayed()
        return _Blocks(array.chunks, {k: d[k] for k in _np.ndindex(*d.shape)})

    def dims(self, k):
        """Block k's dims (x, y, z)."""
        return (self.chunks[2][k[2]], self.chunks[1][k[1]], self.chunks[0][k[0]])

    def adjacent(self, k):
        """The index of block k's neighbour in each of the 26 directions, None past the grid."""
        for a, b, c in _DIRS:
            n = (k[0] + a, k[1] + b, k[2] + c)
            yield n if all(0 <= n[i] < self.shape[i] for i in range(3)) else None

    def halo(self, k):
        """What block k's task takes for its halo: the 26 neighbours' dims and shells (Delayed), None
        past the grid."""
        near = list(self.adjacent(k))
        return [None if n is None else self.dims(n) for n in near], [None if n is None else self.shells[n] for n in near]

    def array(self, dtype):
        def block(k):
            shape = tuple(self.chunks[i][k[i]] for i in range(3))
            return _da.from_delayed(self.values[k], shape, dtype)
        nz, ny, nx = self.shape
        return _da.block([[[block((z, y, x)) for x in range(nx)] for y in range(ny)] for z in range(nz)])


def _relax_chunks(chunks, edge):
    """The chunks the rounds relax: each axis chunked finer than `edge` becomes chunks of `edge`."""
    if edge is None:
        return chunks
    if int(edge) < 1:
        raise InvalidArgument(f"relax_edge must be a positive number of voxels or None, not {edge}")
    return tuple(c if min(c) >= edge or len(c) == 1 else int(edge) for c in chunks)


def _chamfer(mask, weights, relax_edge=RELAX_EDGE):
    """The chamfer DT (uint16) of a mask (_mask), exact: each block's own DT first, then blocks
    relaxed against their neighbours' shells, round after round, only where a neighbour's shell
    changed, until none changes. Each task is one call into the library."""
    mask = mask.rechunk(_relax_chunks(mask.chunks, relax_edge))
    m = _Blocks.of(mask)
    origins = dict(_block_origins(mask.chunks))
    keys = sorted(m.values)

    def run(tasks):
        # All three outputs in one persist: a second call for the flags alone would run every block
        # again (the block's task is released once its persisted outputs are made).
        n = len(tasks)
        persisted = _dask.persist(*[tasks[k][i] for i in range(3) for k in tasks])
        flags = _dask.compute(*persisted[2 * n:])
        for i, k in enumerate(tasks):
            values[k], shells[k] = persisted[i], persisted[n + i]
        return dict(zip(tasks, flags))

    values, shells = {}, {}
    edges = {k: [k[2] == 0, k[2] == m.shape[2] - 1, k[1] == 0, k[1] == m.shape[1] - 1, k[0] == 0, k[0] == m.shape[0] - 1]
             for k in keys}
    boxes = run({k: _dask.delayed(_start_block, nout=3, pure=True)(m.values[k], edges[k], weights) for k in keys})
    # Refuse, as chamfer_field does, an object whose distances may not fit 16 bits (the values so far
    # are upper bounds, never wrong).
    found = [(origins[k], b) for k, b in boxes.items() if b is not None]
    if found:
        _voxrig._check_chamfer_fits(weights, [min(o[a] + b[0][a] for o, b in found) for a in range(3)],
                                    [max(o[a] + b[1][a] for o, b in found) for a in range(3)])
    # Round one saw no neighbour: round two relaxes every block against its neighbours' shells.
    dirty, rounds, relaxed = set(keys), 1, len(keys)
    while dirty:
        rounds += 1
        relaxed += len(dirty)
        grid = _Blocks(mask.chunks, values, shells)
        tasks = {}
        for k in sorted(dirty):
            dims, near = grid.halo(k)
            tasks[k] = _dask.delayed(_round_block, nout=3, pure=True)(values[k], weights, dims, *near)
        changed = run(tasks)
        dirty = set()
        for k, c in changed.items():
            if c:
                dirty.update(n for n in grid.adjacent(k) if n is not None)
    return _Blocks(mask.chunks, values, shells), {"metric": "chamfer", "rounds": rounds, "block_relaxations": relaxed}


# ---- public calls ----------------------------------------------------------------------------------


def distance(x, *, metric: str = "chamfer", geometry=None, spacing=None, origin=None, direction=None,
             threshold=None, label=None, block_bytes: int = BLOCK_BYTES, relax_edge=RELAX_EDGE):
    """The exact distance transform of the object in a Dask array indexed ``[z, y, x]``.

    Equal voxel for voxel to :func:`voxrig.distance` on the whole array, whatever the chunking:
    ``metric="chamfer"`` gives uint16 chamfer units (weights follow an anisotropic ``spacing``),
    ``"euclidean"`` float32 mm. The object is the voxels > 0 (or >= ``threshold``, or == ``label``).
    The Euclidean result is a lazy Dask array in the input's chunks; the chamfer result is persisted
    (its rounds compute as they go). ``block_bytes`` caps the blocks the Euclidean passes hold;
    ``relax_edge`` is the smallest block edge the chamfer rounds relax (see ``RELAX_EDGE``).
    ``last_run`` says how many passes or rounds ran.
    """
    _check_array(x)
    spacing, _, _ = _geometry(geometry, spacing, origin, direction)
    spacing = _spacing(spacing)
    m = _mask(x, threshold, label)
    last_run.clear()
    if metric == "euclidean":
        d, run = _edt(m, spacing, block_bytes, squared=False)
        last_run.update(run)
        return d.rechunk(x.chunks)
    if metric != "chamfer":
        raise InvalidArgument(f"metric must be 'chamfer' or 'euclidean', not '{metric}'")
    blocks, run = _chamfer(m, _weights(spacing), relax_edge)
    last_run.update(run)
    return blocks.array(_np.uint16).rechunk(x.chunks)


def _block_origins(chunks):
    """(block index (iz, iy, ix), full-grid index (x, y, z) of its first voxel) of every block."""
    starts = [_np.concatenate([[0], _np.cumsum(c)[:-1]]).astype(int) for c in chunks]  # z, y, x
    out = []
    for iz, z in enumerate(starts[0]):
        for iy, y in enumerate(starts[1]):
            for ix, xx in enumerate(starts[2]):
                out.append(((iz, iy, ix), (int(xx), int(y), int(z))))
    return out


def skeleton(x, *, thinness=None, alpha: float = 0.9, lossless: bool = False, metric: str = "chamfer",
             cull_distance=None, geometry=None, spacing=None, origin=None, direction=None, threshold=None,
             label=None, block_bytes: int = BLOCK_BYTES, relax_edge=RELAX_EDGE) -> Tree:
    """The skeleton tree of the object in a Dask array indexed ``[z, y, x]``.

    Equal to :func:`voxrig.skeleton` on the whole array (the same nodes, parents and weights): the
    exact DT as in :func:`distance`, the skeletal voxels found block by block with a one-voxel halo
    of it, and the exact minimum spanning tree built on the client from the gathered voxels.
    ``lossless=True`` needs the <3,4,5> metric (isotropic spacing): on other metrics the maximal-ball
    test is global, and the call says so (InvalidArgument). ``block_bytes`` and ``relax_edge`` as
    in :func:`distance`.
    """
    _check_array(x)
    spacing, origin, direction = _geometry(geometry, spacing, origin, direction)
    spacing = _spacing(spacing)
    if metric not in ("chamfer", "euclidean"):
        raise InvalidArgument(f"metric must be 'chamfer' or 'euclidean', not '{metric}'")
    weights = None if metric == "euclidean" else _weights(spacing)
    dims = _dims(x)
    # The library's own checks of every option, before any work.
    _voxrig._check_block_options(list(dims), list(spacing), weights, thinness, lossless, alpha, cull_distance)
    m = _mask(x, threshold, label)
    last_run.clear()
    if weights is None:
        field, run = _edt(m, spacing, block_bytes, squared=True)
        blocks = _Blocks.of(field)
    else:
        blocks, run = _chamfer(m, weights, relax_edge)
    direction = None if direction is None else _np.asarray(direction, dtype=float).reshape(3, 3)
    # Neighbours' shells as arguments of their own (not a list): Dask then adds no task to build a list.
    parts = []
    for k, o in _block_origins(blocks.chunks):
        near_dims, near = blocks.halo(k)
        parts.append(_dask.delayed(_skeleton_block, pure=True)(blocks.values[k], list(o), list(dims), list(spacing),
                                                               None if origin is None else list(origin), direction,
                                                               weights, thinness, lossless, near_dims, *near))
    parts = list(_dask.compute(*parts))
    run["blocks"] = len(parts)
    run["skeletal_voxels"] = int(sum(len(p[0]) for p in parts))
    last_run.update(run)
    return _voxrig._tree_from_blocks(parts, list(dims), list(spacing), None if origin is None else list(origin),
                                     direction, weights, thinness, lossless, float(alpha), cull_distance, "the array")


def _skeleton_block(values, origin, dims, spacing, origin_mm, direction, weights, thinness, lossless, neighbour_dims,
                    *shells):
    return _voxrig._skeleton_block(_np.ascontiguousarray(values), origin, dims, spacing, origin_mm, direction, weights,
                                   thinness, lossless, neighbour_dims, shells)


# ---- label maps --------------------------------------------------------------------------------


def skeleton_labels(x, *, thinness=None, alpha: float = 0.9, lossless: bool = False, metric: str = "chamfer",
                    cull_distance=None, only=None, max_labels: int = 65535, rig: bool = False, significance: float = 1.0,
                    bones: int = 48, blend: bool = True, centerline: bool = True, dust: int = 0, resample: float = 1.0,
                    geometry=None, spacing=None, origin=None, direction=None, skipped: dict | None = None) -> dict:
    """Every label's centreline (or, with ``centerline=False``, skeleton tree) of a label map held as a
    Dask array indexed ``[z, y, x]``: a dict label -> Tree, equal bit for bit to
    :func:`voxrig.skeleton_labels` on the whole array, whatever the chunks (``tree.to_swc`` writes the
    same bytes).

    How: every step of a label's tree reads the label's voxels in its bounding box and nothing else.
    One task a chunk finds the boxes of the labels it holds (and their voxels); the client joins them
    into each label's box; then one task a label cuts that box out of the array (Dask fetches the
    chunks it overlaps) and runs the in-memory path on the crop, placed at its full-grid offset.
    A label's box is read once; a long label whose box spans the map reads that much of it.
    The keywords are :func:`voxrig.skeleton_labels`'s; ``dust`` drops labels under that many voxels
    before any box is read.
    """
    _check_array(x)
    if _np.dtype(x.dtype).kind not in "iu" or _np.dtype(x.dtype).itemsize > 4:
        raise InvalidArgument(f"a label map holds integer labels of at most 32 bits; this array holds {x.dtype}")
    spacing, origin, direction = _geometry(geometry, spacing, origin, direction)
    spacing = _spacing(spacing)
    dims = _dims(x)
    if only is not None and not isinstance(only, str):
        only = ",".join(str(int(v)) for v in only)
    options = _label_options(locals(), only)
    # Every option checked by the library before any work (a map of background only is refused
    # after the options are).
    try:
        _voxrig.skeleton_labels(_volume_of(_np.zeros((1, 1, 1), _np.uint8)), dict(options, labels=None))
    except InvalidData:
        pass
    boxes = []
    for k, o in _block_origins(x.chunks):
        block = x.blocks[k]
        boxes.append(_dask.delayed(_label_boxes, pure=True)(block, list(o), max_labels))
    found = {}
    for labels, voxels, lo, hi in _dask.compute(*boxes):
        for i, label in enumerate(labels.tolist()):
            if label in found:
                n, a, b = found[label]
                found[label] = (n + int(voxels[i]), _np.minimum(a, lo[i]), _np.maximum(b, hi[i]))
            else:
                found[label] = (int(voxels[i]), lo[i].copy(), hi[i].copy())
    if len(found) > max_labels:
        raise InvalidArgument(f"the volume holds more than {max_labels} labels: raise max_labels if it is a label map")
    if not found:
        raise InvalidData("the volume holds no label but 0 (background)")
    picked = sorted(found)
    if only is not None:
        picked = _select(only, picked)
    why = {}
    tasks, names = [], []
    direction = None if direction is None else _np.asarray(direction, dtype=float).reshape(-1).tolist()
    for label in picked:
        n, lo, hi = found[label]
        if n < dust:
            why[label] = f"dust: {n} voxels, under --dust {dust}"
            continue
        crop = x[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1]
        one = dict(options, labels=str(label))
        tasks.append(_dask.delayed(_label_tree, pure=True)(crop, lo.tolist(), list(dims), list(spacing),
                                                         None if origin is None else list(origin), direction, one, label))
        names.append(label)
    trees = {}
    for label, (tree, reason) in zip(names, _dask.compute(*tasks)):
        if tree is not None:
            trees[label] = tree
        else:
            why[label] = reason
    if skipped is not None:
        skipped.update(why)
    return trees


def _select(only, present):
    """The labels of `present` that "3,7-12" names (a leading '-' is a minus sign); every single
    label named must be present, as in memory."""
    ranges = []
    for part in only.split(","):
        part = part.strip()
        dash = part.find("-", 1)
        try:
            a, b = (int(part), int(part)) if dash < 0 else (int(part[:dash]), int(part[dash + 1:]))
        except ValueError:
            raise InvalidArgument(f"'{only}' is not a list of labels and ranges (as 3,7-12)") from None
        if b < a:
            raise InvalidArgument(f"'{part}': a range A-B needs A <= B")
        ranges.append((a, b))
    have = set(present)
    absent = [a for a, b in ranges if a == b and a not in have]
    if absent:
        raise InvalidArgument(f"labels asked for are not in the volume ({', '.join(map(str, absent[:8]))})")
    picked = [l for l in present if any(a <= l <= b for a, b in ranges)]
    if not picked:
        raise InvalidArgument("no label of the volume is in the list")
    return picked


def _label_boxes(block, origin, max_labels):
    return _voxrig._label_boxes(_volume_of(block), origin, max_labels)


def _label_tree(crop, offset, dims, spacing, origin, direction, options, label):
    trees, why = _voxrig._label_trees_in(_volume_of(crop), offset, dims, spacing, origin, direction, options)
    return (trees.get(label), why.get(label))


def _volume_of(block):
    from . import _volume

    return _volume(_np.ascontiguousarray(block))


# ---- Zarr --------------------------------------------------------------------------------------


def to_zarr(x, path, *, geometry=None, spacing=None, origin=None, direction=None, component=None, overwrite=False):
    """Writes a Dask (or NumPy) array indexed ``[z, y, x]`` to a Zarr store, with its geometry in the
    store's attributes (``voxrig:spacing``, ``voxrig:origin``, ``voxrig:direction``, x first), which
    :func:`from_zarr` reads back."""
    import zarr

    if not isinstance(x, _da.Array):
        x = _da.from_array(_np.asarray(x))
    spacing, origin, direction = _geometry(geometry, spacing, origin, direction)
    g = Geometry(_spacing(spacing), origin if origin is not None else (0.0, 0.0, 0.0), direction)
    _da.to_zarr(x, _os.fspath(path), component=component, overwrite=overwrite)
    arr = zarr.open(_os.fspath(path), mode="r+", path=component or "")
    arr.attrs.update({"voxrig:spacing": list(g.spacing), "voxrig:origin": list(g.origin),
                      "voxrig:direction": g.direction.tolist()})


def from_zarr(path, *, component=None):
    """A Zarr array as ``(dask_array, Geometry)``: the geometry from the attributes :func:`to_zarr`
    writes (1 mm, origin 0, identity when the store has none), the chunks the store's. Raises
    IoError for a path that holds no Zarr array, InvalidData for a group or malformed attributes."""
    import zarr

    where = _os.fspath(path) + (f" ({component})" if component else "")
    try:
        arr = zarr.open(_os.fspath(path), mode="r", path=component or "")
    except (ValueError, OSError) as e:  # zarr's PathNotFoundError is a ValueError
        raise IoError(f"'{where}': cannot open it as a Zarr array ({e})") from None
    if not isinstance(arr, zarr.Array):
        raise InvalidData(f"'{where}': a Zarr group, not an array (name one with component=)")
    a = arr.attrs.asdict()
    try:
        g = Geometry(_spacing(a.get("voxrig:spacing", (1.0, 1.0, 1.0))), a.get("voxrig:origin", (0.0, 0.0, 0.0)),
                     a.get("voxrig:direction"))
        if len(g.origin) != 3 or not all(_math.isfinite(v) for v in g.origin) or not _np.isfinite(g.direction).all():
            raise ValueError("origin must be 3 finite values and direction a finite 3x3 matrix")
    except (TypeError, ValueError) as e:
        raise InvalidData(f"'{where}': its voxrig geometry attributes are malformed: {e}") from None
    return _da.from_zarr(arr), g


# ---- frames on the workers ---------------------------------------------------------------------------

_CLIPS: dict = {}  # per worker process: (tree, animation) -> voxrig._Clip


def _clip(tree_bytes, token, animation, stamp, tolerance, fps):
    # Every task carries the tree itself (its file form, as bytes) rather than depending on a task
    # that holds it: a frame then never waits on another worker, a lost one included. Each worker
    # parses it once.
    key = (token, animation, stamp, tolerance, fps)
    clip = _CLIPS.get(key)
    if clip is None:
        if len(_CLIPS) > 8:
            _CLIPS.clear()
        import pickle

        clip = _CLIPS[key] = _voxrig._Clip(pickle.loads(tree_bytes), animation, tolerance, fps)
    return clip


def _write_frame(tree_bytes, token, animation, stamp, tolerance, fps, frame, path, blend):
    _clip(tree_bytes, token, animation, stamp, tolerance, fps).write_frame(frame, path, blend)
    return path


def _render_frame(tree_bytes, token, animation, stamp, tolerance, fps, frame, path, blend, mode, width, height, az, el):
    _clip(tree_bytes, token, animation, stamp, tolerance, fps).render_frame(frame, path, blend, mode, width, height, az, el)
    return path


_EXTENSIONS = {"vdb": ".vdb", "nrrd": ".nrrd", "nii": ".nii.gz"}


def _frames(tree, animation, out_dir, ext, tolerance, fps, make_task):
    """Runs one task a frame and moves the frames into out_dir: all of them or none."""
    if not isinstance(tree, Tree):
        raise TypeError(f"expected a voxrig.Tree, not {type(tree).__name__}")
    # Workers read the animation (and the pose files it names) from its path, as the client does.
    animation = _os.path.abspath(_os.fspath(animation))
    frames = _voxrig._Clip(tree, animation, float(tolerance), float(fps)).frames  # checked here first
    st = _os.stat(animation)
    stamp = (st.st_mtime_ns, st.st_size)
    out_dir = _os.fspath(out_dir)
    created = not _os.path.exists(out_dir)
    _os.makedirs(out_dir, exist_ok=True)
    staging = _os.path.join(out_dir, f".voxrig-frames-{_uuid.uuid4().hex}")
    _os.mkdir(staging)
    try:
        import hashlib
        import pickle

        tree_bytes = pickle.dumps(tree)
        tree_d = (tree_bytes, hashlib.sha1(tree_bytes).hexdigest())
        tasks = [make_task(tree_d, animation, stamp, float(tolerance), float(fps), f,
                           _os.path.join(staging, f"frame_{f + 1:04d}{ext}")) for f in range(frames)]
        _dask.compute(*tasks)
        for name in _os.listdir(out_dir):
            if name.startswith("frame_") and name.endswith(ext):
                _os.remove(_os.path.join(out_dir, name))
        done = []
        for f in range(frames):
            name = f"frame_{f + 1:04d}{ext}"
            _os.replace(_os.path.join(staging, name), _os.path.join(out_dir, name))
            done.append(_os.path.join(out_dir, name))
        return done
    except BaseException:
        if created:
            _shutil.rmtree(out_dir, ignore_errors=True)
        raise
    finally:
        _shutil.rmtree(staging, ignore_errors=True)


def animate(tree, animation, out_dir, *, format: str = "vdb", blend: bool = False, tolerance: float = 2.0,
            fps: float = 0) -> list:
    """Regrows every frame of an animation (voxrig JSON, BVH or glTF) of `tree` on the workers.

    Writes ``out_dir/frame_0001.vdb`` ... (``format`` "vdb", "nrrd" or "nii"), the same files as
    ``voxrig animate``: each frame is one task, written into a staging folder inside ``out_dir`` and
    moved in once every frame is done, so ``out_dir`` holds all the new frames or none (older frames
    of that format are replaced). A worker lost mid-frame leaves no partial file: Dask reruns its
    frames on the other workers. The animation (and any pose file it names) and ``out_dir`` must be
    where every worker can read and write them (a shared file system on a cluster). Returns the frame paths.
    """
    if format not in _EXTENSIONS:
        raise InvalidArgument(f"frame format '{format}' (use vdb, nrrd or nii)")

    def task(tree_d, animation, stamp, tol, fps_, f, path):
        return _dask.delayed(_write_frame, pure=False)(*tree_d, animation, stamp, tol, fps_, f, path, bool(blend))

    return _frames(tree, animation, out_dir, _EXTENSIONS[format], tolerance, fps, task)


def render_frames(tree, animation, out_dir, *, mode: str = "shaded", view=(35.0, 25.0), size=(512, 512),
                  blend: bool = False, tolerance: float = 2.0, fps: float = 0) -> list:
    """Renders every frame of an animation of `tree` on the workers: ``out_dir/frame_0001.png`` ...,
    with one fixed camera (the grid's) as ``voxrig animate --video`` uses; all frames or none, as
    :func:`animate`. ``view=(azimuth, elevation)`` in degrees, ``size=(width, height)``."""
    try:
        az, el = (float(v) for v in view)
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InvalidArgument("view must be (azimuth, elevation) in degrees and size (width, height) in pixels") from None

    def task(tree_d, animation, stamp, tol, fps_, f, path):
        return _dask.delayed(_render_frame, pure=False)(*tree_d, animation, stamp, tol, fps_, f, path, bool(blend),
                                                         mode, w, h, az, el)

    return _frames(tree, animation, out_dir, ".png", tolerance, fps, task)
