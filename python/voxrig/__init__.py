"""voxrig: rig and animate voxel volumes through their skeleton, from Python.

The same library as the ``voxrig`` command: read a scan, compute its distance transform and its
skeleton tree (an exact minimum spanning tree of the skeletal voxels), pose its limbs, regrow the
volume from balls around the moved skeleton, and render it.

Conventions, the same in every call:

* Arrays are indexed ``[z, y, x]``: x is the fastest axis, as voxrig stores its grids and as a
  C-contiguous NumPy array of shape ``(nz, ny, nx)`` holds them.
* Geometry is given **x first**: ``spacing=(sx, sy, sz)`` in mm, ``origin=(ox, oy, oz)`` (the
  centre of voxel [0, 0, 0], mm), ``direction`` a 3x3 matrix whose columns are the x, y and z axes
  in world space. That is the order of file headers and of the CLI's ``--spacing``, and the
  reverse of SciPy's ``sampling``.
* Arrays come in without a copy: a C-contiguous bool, (u)int8/16/32, float32 or float64 array is
  read where it lies (other integer arrays are first turned into a mask by NumPy). Results own
  their C++ buffer: no copy on the way out either.
* Radii are in the metric's unit: chamfer units for the <3,4,5> chamfer metric (3 a voxel step,
  ``Tree.unit_mm`` mm each), mm for the Euclidean metric.
* Every heavy call releases the GIL and honours Ctrl-C (KeyboardInterrupt) at the running step's
  next check, a fraction of a second.
* Errors: :class:`InvalidArgument` and :class:`InvalidData` are ``ValueError`` s, :class:`IoError`
  an ``OSError``, :class:`OverBudget` a ``MemoryError``; a wrong dtype is a ``TypeError``.

Volumes held in chunks (Dask arrays, Zarr stores) have the same calls, exact across chunks, in
:mod:`voxrig.dask`.
"""

from __future__ import annotations

import os as _os

import numpy as _np

from ._voxrig import (  # noqa: F401  (re-exported)
    Error,
    InvalidArgument,
    InvalidData,
    IoError,
    OverBudget,
    SourceClip,
    Tree,
    Volume,
    memory_budget,
    set_memory_budget,
)
from . import _voxrig

__all__ = [
    "Volume", "Geometry", "Tree", "read", "write", "write_vdb", "compress", "decompress", "read_tree", "distance", "skeleton", "skeleton_labels", "rig", "render",
    "Error", "InvalidArgument", "InvalidData", "IoError", "OverBudget", "memory_budget", "set_memory_budget",
]

_WIDE_INTS = {"int64", "uint64"}


class Geometry:
    """Where the voxels are: ``spacing=(sx, sy, sz)`` in mm, ``origin=(ox, oy, oz)`` (the centre of
    voxel [0, 0, 0], mm) and ``direction`` (3x3, columns the x, y, z axes), all x first.

    Every call that takes an array takes ``geometry=Geometry(...)`` or the same three keywords.
    ``Geometry.of(volume)`` is a Volume's own."""

    def __init__(self, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), direction=None):
        self.spacing = tuple(float(x) for x in spacing)
        self.origin = tuple(float(x) for x in origin)
        self.direction = _np.eye(3) if direction is None else _np.asarray(direction, dtype=float).reshape(3, 3)

    @staticmethod
    def of(volume):
        return Geometry(volume.spacing, volume.origin, volume.direction)

    def __repr__(self):
        return f"Geometry(spacing={self.spacing}, origin={self.origin}, direction={self.direction.tolist()})"


def _geometry(geometry, spacing, origin, direction):
    """The three geometry keywords, from `geometry` where given (not both)."""
    if geometry is None:
        return spacing, origin, direction
    if spacing is not None or origin is not None or direction is not None:
        raise InvalidArgument("give geometry= or spacing/origin/direction, not both")
    if not isinstance(geometry, Geometry):
        raise TypeError(f"geometry must be a voxrig.Geometry, not {type(geometry).__name__}")
    return geometry.spacing, geometry.origin, geometry.direction


def _volume(data, spacing=None, origin=None, direction=None):
    """A Volume for `data` (a Volume, or an array with the geometry given)."""
    if isinstance(data, Volume):
        if spacing is not None or origin is not None or direction is not None:
            return Volume(data.array, spacing=spacing if spacing is not None else data.spacing,
                          origin=origin if origin is not None else data.origin,
                          direction=direction if direction is not None else data.direction)
        return data
    if not isinstance(data, _np.ndarray):
        raise TypeError(f"expected a NumPy array or a voxrig.Volume, not {type(data).__name__}")
    return Volume(data, spacing=spacing, origin=origin, direction=direction)


def _mask_input(data, spacing, origin, direction, threshold, label):
    """The Volume a mask-taking call reads, and the rule left for voxrig to apply.

    64-bit integer arrays have no voxrig grid: NumPy turns them into the mask here."""
    if isinstance(data, _np.ndarray) and data.dtype.name in _WIDE_INTS:
        if data.ndim != 3:
            raise InvalidArgument(f"expected a 3-D array indexed [z, y, x], not a {data.ndim}-D one")
        if not data.flags.c_contiguous:
            raise InvalidArgument("the array is not C-contiguous (a view or a transpose?); pass numpy.ascontiguousarray(a)")
        if threshold is not None and label is not None:
            raise InvalidArgument("give threshold or label, not both")
        mask = data >= threshold if threshold is not None else (data == label if label is not None else data > 0)
        return _volume(mask, spacing, origin, direction), None, None
    return _volume(data, spacing, origin, direction), threshold, label


def read(path, *, series: str = "", spacing=None) -> Volume:
    """Reads a volume file or a folder (a DICOM series, a TIFF stack).

    Any format the CLI reads: NRRD, MetaImage, NIfTI (.nii, .nii.gz), VDB, TIFF, a DICOM folder
    (``series`` picks one SeriesInstanceUID when the folder holds several). ``spacing=(sx, sy, sz)``
    (mm, x first) replaces the spacing the file states. The result's ``array`` is indexed
    ``[z, y, x]`` and owns voxrig's buffer (no copy). Raises IoError, InvalidData, OverBudget.
    """
    return _voxrig.read(_os.fspath(path), series, spacing)


def write(path, volume, *, geometry=None, spacing=None, origin=None, direction=None, compress: bool = False) -> None:
    """Writes a Volume (or a 3-D array indexed ``[z, y, x]`` with its geometry, x first).

    The format follows the extension (.nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, .vdb); the file is
    written to a temporary name and renamed, so it is complete or absent. ``compress`` gzips NRRD
    and MetaImage.
    """
    _voxrig.write(_os.fspath(path), _volume(volume, *_geometry(geometry, spacing, origin, direction)), compress)


def compress(volume, *, lossless: bool = True, thinness=None, metric: str = "chamfer", threshold=None, label=None,
             geometry=None, spacing=None, origin=None, direction=None) -> bytes:
    """The ``.vxs`` bytes of a volume, as ``voxrig compress`` writes them.

    ``lossless`` (the default here) keeps a label map's labels (any integer volume that is not
    0/1, unless ``threshold`` or ``label`` picks an object) and a mask exactly; ``lossless=False``
    stores the object's skeleton at ``thinness``. ``decompress`` gives the volume back.
    """
    v, threshold, label = _mask_input(volume, *_geometry(geometry, spacing, origin, direction), threshold, label)
    return _voxrig.compress(v, lossless, thinness, metric, threshold, label)


def decompress(data) -> Volume:
    """The volume of ``.vxs`` bytes (or a path to a ``.vxs`` file): a label map in its voxel type,
    else the object as a 0/1 uint8 Volume. Raises InvalidData for a damaged file."""
    if isinstance(data, (str, _os.PathLike)):
        with open(data, "rb") as f:
            data = f.read()
    return _voxrig.decompress(bytes(data))


def write_vdb(path, grids, *, active=None) -> None:
    """Writes several Volumes on one grid as the float grids of one ``.vdb`` file, each named by
    its key (``{"density": mask, "grey": values}``), with the grid's index-to-world transform.

    A grid's active voxels are its non-zero ones, or, with ``active`` (a Volume on the same grid),
    exactly the non-zero voxels of ``active`` for every grid (grey values of 0 included).
    ``{"density": mask}`` alone writes the file ``write("x.vdb", mask)`` and ``voxrig reconstruct
    -o x.vdb`` write. The file is complete or absent.
    """
    items = [(str(k), _volume(v)) for k, v in dict(grids).items()]
    _voxrig.write_vdb(_os.fspath(path), items, None if active is None else _volume(active))


def read_tree(path) -> Tree:
    """Reads a skeleton-tree file (.json) that ``voxrig skeleton`` or :meth:`Tree.to_json` wrote."""
    return _voxrig.read_tree(_os.fspath(path))


def distance(mask, *, metric: str = "chamfer", geometry=None, spacing=None, origin=None, direction=None,
             threshold=None, label=None) -> _np.ndarray:
    """The distance transform of the object in `mask` (an array indexed ``[z, y, x]``, or a Volume).

    The object is the voxels > 0 (or >= ``threshold``, or == ``label``). ``metric="chamfer"``: the
    <3,4,5> chamfer DT in chamfer units (uint16; weights follow an anisotropic ``spacing``),
    ``"euclidean"``: the exact Euclidean DT in mm (float32), for ``spacing=(sx, sy, sz)`` (x first).
    Returns an array of the mask's shape that owns its buffer.
    """
    v, threshold, label = _mask_input(mask, *_geometry(geometry, spacing, origin, direction), threshold, label)
    return _voxrig.distance(v, metric, threshold, label)


def skeleton(mask, *, thinness=None, alpha: float = 0.9, lossless: bool = False, metric: str = "chamfer",
             cull_distance=None, geometry=None, spacing=None, origin=None, direction=None, threshold=None,
             label=None) -> Tree:
    """The skeleton tree of the object in `mask` (an array indexed ``[z, y, x]``, or a Volume).

    The same as ``voxrig skeleton``: the distance transform on ``metric``, the skeletal voxels whose
    thinness score exceeds ``thinness`` (the metric's unit; default 2 chamfer units, or 2/3 of the
    smallest spacing in mm), ``lossless`` to keep every centre of a maximal ball as well (regrowth
    then rebuilds the object exactly), and the exact minimum spanning tree with connectivity
    ``alpha`` in [0, 1]. The object is the voxels > 0 (or >= ``threshold``, or == ``label``).
    Raises InvalidData for an empty object or skeleton, InvalidArgument for a parameter out of range.
    """
    v, threshold, label = _mask_input(mask, *_geometry(geometry, spacing, origin, direction), threshold, label)
    return _voxrig.skeleton(v, thinness, alpha, lossless, metric, cull_distance, threshold, label)


def _label_options(kw, only):
    """skeleton_labels()'s keywords as the native call takes them."""
    keys = ("thinness", "alpha", "lossless", "metric", "cull_distance", "max_labels", "rig", "significance", "bones",
            "blend", "centerline", "dust", "resample")
    out = {k: kw[k] for k in keys}
    out["labels"] = only
    return out


def skeleton_labels(labels, *, thinness=None, alpha: float = 0.9, lossless: bool = False, metric: str = "chamfer",
                    cull_distance=None, only=None, max_labels: int = 65535, rig: bool = False,
                    significance: float = 1.0, bones: int = 48, blend: bool = True, centerline: bool = False,
                    dust: int = 0, resample: float = 1.0, geometry=None, spacing=None,
                    origin=None, direction=None, skipped: dict | None = None) -> dict:
    """The skeleton tree of every label of a label map (an integer array indexed ``[z, y, x]``, or a
    Volume; 0 is background), as ``voxrig skeleton LABELS --all-labels``: a dict label -> Tree, each
    equal node for node to ``skeleton(labels, label=L)`` with the same parameters. ``only`` picks
    some, as a string ("3,7-12") or an iterable of labels. ``rig=True`` gives each label's rig (the
    parameters of rig()). ``centerline=True`` gives each label's centreline tree instead, as
    ``--format swc`` writes it (one root per piece, pruned at ``significance``, a node every
    ``resample`` radii; ``tree.to_swc(path)`` writes it). ``dust`` drops labels and pieces under
    that many voxels. Labels whose skeleton is empty at this thinness are left out; pass a dict
    as ``skipped`` to receive label -> reason. Raises InvalidArgument for a float array, more than
    ``max_labels`` labels, or labels in ``only`` that the map does not hold.
    """
    if isinstance(labels, _np.ndarray) and labels.dtype.name in _WIDE_INTS:
        raise InvalidArgument(f"label maps of {labels.dtype.name} have no voxrig grid: convert to uint32 or int32")
    v = _volume(labels, *_geometry(geometry, spacing, origin, direction))
    if only is not None and not isinstance(only, str):
        only = ",".join(str(int(x)) for x in only)
        if not only:
            raise InvalidArgument("only= names no label")
    trees, why = _voxrig.skeleton_labels(v, _label_options(locals(), only))
    if skipped is not None:
        skipped.update(why)
    return trees


def rig(mask, *, template: str = "auto", significance: float = 1.0, bones: int = 48, blend: bool = True, thinness=None,
        alpha: float = 0.9, lossless: bool = False, metric: str = "chamfer", geometry=None, spacing=None, origin=None,
        direction=None, threshold=None, label=None, frame: str = "fit", fill_cavities: int = 8,
        denoise: str = "auto", detail: str = "body") -> Tree:
    """The rig of the object in `mask`, as ``voxrig rig``: its skeleton tree (the parameters of
    skeleton()), bridged through the object so that it regrows with the object's pieces, with a few
    joints at forks, ends and bends: leaf branches that reach less than ``significance`` radii beyond
    the ball they leave from are pruned, at most ``bones`` bones are kept (the most significant), and
    poses blend near joints unless ``blend`` is False. ``tree.joints()`` lists them, with limits.

    ``template``: "humanoid" or "quadruped" fit that template's joints and names (pelvis, knee.L, ...,
    docs/rig.md); "auto" (the default) the better of the two, or the rig above for a shape that fits
    neither; "none" the rig above. A forced template that cannot fit raises voxrig.InvalidData.
    ``frame``: "lps" when the world is a patient's LPS frame (a DICOM or NIfTI scan): a template's
    .L side is then at +x; "fit" (the default) takes it from the fitted body (up x front), as
    ``voxrig rig --frame``. ``fill_cavities``: enclosed holes of at most this many voxels (a noisy
    scan's) are filled before the distance transform, as ``voxrig rig --fill-cavities``; 0 keeps them.
    ``denoise``: "auto" (the default) rigs the object's 3x3x3 majority vote where its skeleton says
    the surface is noisy (voxel-scale speckle, as a thresholded scan's), "on" always, "off" never,
    as ``voxrig rig --denoise``. ``detail``: "hands" fits a humanoid's fingers too, where the hands
    show them (thumb.L.1 ... pinky.R.tip), as ``voxrig rig --detail hands``; "body" (the default) not.
    """
    v, threshold, label = _mask_input(mask, *_geometry(geometry, spacing, origin, direction), threshold, label)
    return _voxrig.rig(v, thinness, alpha, lossless, metric, threshold, label, significance, bones, blend, template,
                       frame, fill_cavities, denoise, detail)


def read_clip(path) -> SourceClip:
    """A BVH clip of any skeleton, read once (its joint names, parents, frames and fps), to retarget
    onto rigs with ``tree.retarget(clip)``."""
    return _voxrig.read_clip(_os.fspath(path))


def _tree_retarget(self, clip, map=None):
    """The clip retargeted onto this rig by its joints' names, as ``voxrig animate --anim clip.bvh
    [--map MAP.json]``: ``map`` a dict {clip joint: rig joint}, else the built-in Mixamo, CMU or
    Rigify names or the rig's own. Returns a clip with ``frames``, ``fps``, ``tree(frame)``,
    ``write_frame(...)``, and ``map``, ``mapped`` and ``skipped`` saying how it was mapped."""
    c, info = _voxrig._retarget(self, clip, map)
    c.map, c.mapped, c.skipped, c.root_scale = info["map"], info["mapped"], info["skipped"], info["root_scale"]
    return c


Tree.retarget = _tree_retarget


def _tree_load_clip(self, path, fps: float = 0.0):
    """A clip file onto this rig as ``voxrig animate RIG --anim FILE`` reads it: a BVH or glb that
    voxrig wrote for this rig exactly, any other BVH retargeted by its joints' names (the built-in
    maps; for a map of your own, ``tree.retarget(read_clip(path), map=...)``). The clip has
    ``frames``, ``fps``, ``joint_names``, ``bone_matrices(frame)`` (per joint, the 4x4 map from the
    rest world to the posed world, mm), ``tree(frame)`` and ``write_frame(...)``."""
    return _voxrig._Clip(self, _os.fspath(path), 2.0, float(fps))


Tree.load_clip = _tree_load_clip


def render(data, *, mode: str = "shaded", view=(35.0, 25.0), size=(512, 512), iso=None, window=None,
           skeleton: Tree | None = None, geometry=None, spacing=None, origin=None, direction=None) -> _np.ndarray:
    """A picture of a volume (an array indexed ``[z, y, x]`` or a Volume) or of a Tree.

    ``mode``: "shaded" (the iso-surface at ``iso``: default 0.5 for data in [0, 1], else the middle of
    the value range), "mip" or "dvr" (``window=(low, high)`` the value range, default the data's).
    ``view=(azimuth, elevation)`` in degrees (+z up), as ``voxrig render --view``. A Tree is rendered as its regrown object with the tree drawn
    over it; ``skeleton=tree`` draws a tree over a volume. ``size=(width, height)`` in pixels.
    Returns an ``(height, width, 4)`` uint8 RGBA array, row 0 at the top, that owns its buffer.
    """
    tree = skeleton
    if isinstance(data, Tree):
        tree = data if tree is None else tree
        v = data.regrow()
    else:
        v = _volume(data, *_geometry(geometry, spacing, origin, direction))
    try:
        azimuth, elevation = (float(x) for x in view)
        w, h = (int(x) for x in size)
    except (TypeError, ValueError):
        raise InvalidArgument("view must be (azimuth, elevation) in degrees and size (width, height) in pixels") from None
    return _voxrig.render(v, tree, mode, w, h, azimuth, elevation, None if iso is None else float(iso), window)


def _tree_to_networkx(self):
    """The tree as a ``networkx.Graph``: one node per tree node (its id), with attributes ``voxel``,
    ``position`` (index space, x first), ``world`` (mm), ``dt`` (the metric's unit), ``radius_mm``
    and ``cmb``; one edge per parent link, with ``length_mm`` (world distance of the centres)."""
    import networkx as nx

    nodes = self.nodes
    g = nx.Graph(metric=self.metric, dt_unit=self.dt_unit, root=self.root)
    for i, n in enumerate(nodes):
        g.add_node(i, voxel=tuple(int(x) for x in n["voxel"]), position=tuple(float(x) for x in n["position"]),
                   world=tuple(float(x) for x in n["world"]), dt=float(n["dt"]), radius_mm=float(n["radius_mm"]),
                   cmb=bool(n["cmb"]))
    for i, n in enumerate(nodes):
        p = int(n["parent"])
        if p >= 0:
            g.add_edge(p, i, length_mm=float(_np.linalg.norm(nodes["world"][i] - nodes["world"][p])))
    return g


Tree.to_networkx = _tree_to_networkx
