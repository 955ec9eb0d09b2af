"""The Python module against the CLI, SciPy and its own promises (zero copies, the GIL, errors).

Run by ctest (python_module) with PYTHONPATH at build/python and VOXRIG_CLI the voxrig binary.
"""
import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest
import scipy.ndimage as ndi

import voxrig

CLI = os.environ.get("VOXRIG_CLI", "voxrig")


def cli(*args):
    out = subprocess.run([CLI, *map(str, args), "--json", "-q"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def ellipsoid(shape=(25, 29, 41), radii=(9, 11, 16)):
    """A solid ellipsoid, indexed [z, y, x] (odd sizes: its centre is a voxel, so its medial ridge
    is one voxel thick and passes the default thinness)."""
    z, y, x = np.indices(shape)
    c = [(s - 1) / 2 for s in shape]
    return ((z - c[0]) / radii[0]) ** 2 + ((y - c[1]) / radii[1]) ** 2 + ((x - c[2]) / radii[2]) ** 2 <= 1.0


@pytest.fixture(scope="module")
def insect(tmp_path_factory):
    """The built-in insect, written by the CLI, and read back by the module."""
    d = tmp_path_factory.mktemp("insect")
    path = d / "insect.nrrd"
    subprocess.run([CLI, "generate", "insect", "-o", str(path), "-q"], check=True)
    return path


# ---- zero copies ---------------------------------------------------------------------------------

def test_an_array_comes_in_without_a_copy():
    a = np.zeros((5, 6, 7), np.float32)
    v = voxrig.Volume(a, spacing=(0.5, 0.6, 0.7))
    assert v._data_pointer() == a.ctypes.data
    assert v.array is a
    assert v.shape == (5, 6, 7) and v.spacing == (0.5, 0.6, 0.7) and v.dtype == "float32"
    a[1, 2, 3] = 9  # the Volume reads the array where it lies
    assert v.array[1, 2, 3] == 9


def test_np_asarray_of_a_volume_is_its_array_not_a_0d_object(insect):
    # np.asarray(volume) gave a 0-d object array: the Volume now speaks NumPy's array protocol.
    v = voxrig.read(insect)
    a = np.asarray(v)
    assert a.shape == v.shape and a.dtype == np.uint8
    assert a.__array_interface__["data"][0] == v._data_pointer()  # no copy
    f = np.asarray(v, dtype=np.float32)
    assert f.dtype == np.float32 and np.array_equal(f, a)
    assert np.array(v, copy=True).__array_interface__["data"][0] != v._data_pointer()
    assert int(np.sum(v)) == int(a.sum()) and len(v) == v.shape[0]
    assert "shape=(128, 128, 128)" in repr(v) and "uint8" in repr(v)
    d = np.from_dlpack(v)  # DLPack: the same buffer for other array libraries
    assert d.__array_interface__["data"][0] == v._data_pointer()


def test_a_result_owns_the_cpp_buffer(insect):
    v = voxrig.read(insect)
    arr = v.array
    assert arr.__array_interface__["data"][0] == v._data_pointer()
    assert not arr.flags.owndata and arr.base is not None  # a view of voxrig's own buffer
    del v  # the array keeps the buffer alive
    assert arr.sum() > 0


def test_results_stay_valid_after_their_inputs_go():
    m = ellipsoid()
    d = voxrig.distance(m)
    del m
    assert d.dtype == np.uint16 and d.max() > 0


# ---- the same answers as the CLI ------------------------------------------------------------------

def test_skeleton_equals_the_cli(insect, tmp_path):
    t = voxrig.skeleton(voxrig.read(insect), thinness=2.0)
    j = cli("skeleton", insect, "--thinness", 2.0, "-o", tmp_path / "t.json")
    assert len(t) == j["skeletal_voxels"]
    back = voxrig.read_tree(tmp_path / "t.json")
    assert np.array_equal(back.nodes["voxel"], t.nodes["voxel"])
    assert np.array_equal(back.nodes["parent"], t.nodes["parent"])
    assert back.root == t.root
    # regrowth equals the CLI's reconstruct, voxel for voxel
    cli("reconstruct", tmp_path / "t.json", "-o", tmp_path / "r.nrrd")
    assert np.array_equal(voxrig.read(tmp_path / "r.nrrd").array, t.regrow().array)


def test_rig_equals_the_cli(insect, tmp_path):
    r = voxrig.rig(voxrig.read(insect), bones=20)
    j = cli("rig", insect, "--bones", 20, "-o", tmp_path / "rig.json")
    assert r.is_rig and len(r) == j["nodes"]
    joints = r.joints()
    assert len(joints) == j["joints"] and len(joints) <= 21
    assert all("limits" in x for x in joints) and joints[0]["name"] == "root"
    back = voxrig.read_tree(tmp_path / "rig.json")
    assert [x["name"] for x in back.joints()] == [x["name"] for x in joints]
    # one piece at rest and posed at the first bend, as the CLI regrows it
    rest = r.regrow().array
    assert ndi.label(rest, structure=np.ones((3, 3, 3)))[1] == 1
    bend = next(x for x in joints if x["kind"] == "bend")
    posed = r.pose({"rotations": [{"at": bend["world"], "axis": [1, 0, 0], "angle": 50}]})
    assert ndi.label(posed.regrow().array, structure=np.ones((3, 3, 3)))[1] == 1
    with pytest.raises(voxrig.InvalidArgument):
        voxrig.rig(voxrig.read(insect), bones=0)


def test_rig_fills_small_cavities_as_the_cli_does_and_never_writes_the_callers_array(tmp_path):
    # A slab with one-voxel holes inside: the rig is that of the slab without them (3 joints),
    # unless fill_cavities=0 keeps them (as voxrig rig --fill-cavities 0: 15 joints). The array
    # comes in without a copy, and the first version filled the caller's own holes.
    m = np.zeros((20, 24, 60), np.uint8)
    m[4:16, 6:18, 4:56] = 1
    holed = m.copy()
    for x in (12, 25, 38):
        holed[9, 11, x] = 0
    before = holed.copy()
    filled = voxrig.rig(holed, template="none")
    assert np.array_equal(holed, before)
    solid = voxrig.rig(m, template="none")
    assert len(filled) == len(solid) and len(filled.joints()) == len(solid.joints())
    kept = voxrig.rig(holed, template="none", fill_cavities=0)
    assert len(kept.joints()) > len(filled.joints())
    voxrig.write(tmp_path / "holed.nrrd", holed)
    j = cli("rig", tmp_path / "holed.nrrd", "--template", "none", "-o", tmp_path / "r.json")
    assert j["cavities_filled"] == 3 and j["nodes"] == len(filled)
    with pytest.raises(voxrig.InvalidArgument):
        voxrig.rig(holed, fill_cavities=-1)


def test_rig_votes_a_speckled_surface_away_as_the_cli_does(tmp_path):
    # A slab whose surface voxels are flipped at random (a scan thresholded without smoothing):
    # every speck is a skeletal voxel, and the rig grew ends all over it. denoise="auto" rigs its
    # 3x3x3 majority vote (far fewer joints, as voxrig rig --denoise auto); "off" keeps the specks.
    rng = np.random.default_rng(4)
    m = np.zeros((24, 28, 64), np.uint8)
    m[4:20, 6:22, 4:60] = 1
    band = ndi.binary_dilation(m) & ~ndi.binary_erosion(m)
    flip = band & (rng.random(m.shape) < 0.4)
    m[flip] = 1 - m[flip]
    m = (ndi.label(m, structure=np.ones((3, 3, 3)))[0] == 1).astype(np.uint8)
    before = m.copy()
    auto = voxrig.rig(m, template="none")
    off = voxrig.rig(m, template="none", denoise="off")
    assert np.array_equal(m, before)
    assert 4 * len(auto.joints()) <= 3 * len(off.joints())
    voxrig.write(tmp_path / "speckled.nrrd", m)
    j = cli("rig", tmp_path / "speckled.nrrd", "--template", "none", "-o", tmp_path / "r.json")
    assert j["denoised"] and j["denoise_votes"] >= 1 and j["joints"] == len(auto.joints())
    assert j["surface_noise"]["one_voxel_share"] >= 0.45
    with pytest.raises(voxrig.InvalidArgument):
        voxrig.rig(m, denoise="maybe")


def test_a_tree_written_by_the_module_is_read_by_the_cli(insect, tmp_path):
    t = voxrig.skeleton(voxrig.read(insect), lossless=True)
    t.to_json(tmp_path / "m.json")
    j = cli("joints", tmp_path / "m.json")
    assert j["joints"] == t.joints()
    # lossless: the regrowth is the object exactly
    assert np.array_equal(t.regrow().array, (voxrig.read(insect).array > 0).astype(np.uint8))


def test_pose_equals_the_cli(insect, tmp_path):
    t = voxrig.skeleton(voxrig.read(insect))
    t.to_json(tmp_path / "t.json")
    joint = next(j for j in t.joints() if j["kind"] == "branch")
    child = next(j for j in t.joints() if j["parent"] == joint["name"])
    pose = {"rotations": [{"joint": joint["name"], "child": child["name"], "axis": [0, 0, 1], "angle": 40}]}
    (tmp_path / "p.json").write_text(json.dumps(pose))
    cli("pose", tmp_path / "t.json", "--pose", tmp_path / "p.json", "-o", tmp_path / "posed.json")
    a = voxrig.read_tree(tmp_path / "posed.json")
    b = t.pose(pose)
    assert np.array_equal(a.nodes["position"], b.nodes["position"])
    assert not np.array_equal(b.nodes["position"], t.nodes["position"])


def test_distance_equals_the_cli(insect, tmp_path):
    for metric in ("chamfer", "euclidean"):
        cli("distance", insect, "--metric", metric, "-o", tmp_path / f"{metric}.nrrd")
        mine = voxrig.distance(voxrig.read(insect), metric=metric)
        assert np.array_equal(voxrig.read(tmp_path / f"{metric}.nrrd").array, mine)


# ---- against SciPy --------------------------------------------------------------------------------

def test_euclidean_distance_equals_scipy_with_spacing():
    rng = np.random.default_rng(7)
    m = ndi.binary_opening(rng.random((20, 24, 28)) < 0.7, iterations=1)
    spacing = (0.7, 0.9, 1.6)  # x, y, z
    mine = voxrig.distance(m, metric="euclidean", spacing=spacing)
    # SciPy's sampling is per array axis: z, y, x. voxrig treats the outside of the grid as
    # background, so SciPy gets a one-voxel background border.
    ref = ndi.distance_transform_edt(np.pad(m, 1), sampling=spacing[::-1])[1:-1, 1:-1, 1:-1]
    assert mine.dtype == np.float32
    np.testing.assert_allclose(mine, ref.astype(np.float32), rtol=0, atol=1e-5)


def test_chamfer_distance_equals_a_brute_force_reference():
    m = ellipsoid((9, 10, 11), (3, 4, 5))
    d = voxrig.distance(m)
    bg = np.argwhere(~np.pad(m, 1)) - 1
    for p in np.argwhere(m)[::7]:
        q = np.abs(bg - p)
        q.sort(axis=1)  # small, middle, large
        cost = 5 * q[:, 0] + 4 * (q[:, 1] - q[:, 0]) + 3 * (q[:, 2] - q[:, 1])
        assert d[tuple(p)] == cost.min()


# ---- the tree's views -----------------------------------------------------------------------------

def test_nodes_are_a_structured_array_with_world_positions():
    v = voxrig.Volume(ellipsoid(), spacing=(0.5, 0.5, 2.0), origin=(10, 20, 30))
    t = voxrig.skeleton(v)
    n = t.nodes
    assert set(n.dtype.names) == {"voxel", "position", "world", "dt", "radius_mm", "parent", "cmb"}
    i = 3
    x, y, z = n["voxel"][i]
    np.testing.assert_allclose(n["world"][i], [10 + 0.5 * x, 20 + 0.5 * y, 30 + 2.0 * z])
    assert (n["parent"] == -1).sum() == len(t.roots)
    np.testing.assert_allclose(n["radius_mm"], n["dt"] * t.unit_mm)


def test_to_networkx_is_the_tree(tmp_path):
    t = voxrig.skeleton(ellipsoid())
    g = t.to_networkx()
    import networkx as nx
    assert g.number_of_nodes() == len(t)
    assert nx.is_forest(g) and nx.number_connected_components(g) == len(t.roots)
    t.to_swc(tmp_path / "t.swc")
    rows = [l for l in (tmp_path / "t.swc").read_text().splitlines() if l and not l.startswith("#")]
    assert len(rows) == len(t)


def test_render_gives_rgba_with_the_object_in_the_middle():
    img = voxrig.render(ellipsoid(), size=(64, 48), view=(35, 25))
    assert img.shape == (48, 64, 4) and img.dtype == np.uint8 and (img[..., 3] == 255).all()
    centre, corner = img[24, 32, :3].astype(int), img[1, 1, :3].astype(int)
    assert abs(centre - corner).sum() > 60
    tree_img = voxrig.render(voxrig.skeleton(ellipsoid()), size=(64, 48))
    assert tree_img.shape == (48, 64, 4)


def test_render_equals_the_cli(insect, tmp_path):
    import matplotlib.image
    for extra, kw in (([], {}), (["--mode", "mip"], {"mode": "mip"})):
        subprocess.run([CLI, "render", str(insect), "-o", str(tmp_path / "a.png"), "--size", "80x60", "--view", "20,30", "-q", *extra],
                       check=True)
        cli_png = np.rint(matplotlib.image.imread(tmp_path / "a.png")[..., :3] * 255).astype(np.uint8)
        mine = voxrig.render(voxrig.read(insect), size=(80, 60), view=(20, 30), **kw)
        assert np.array_equal(mine[..., :3], cli_png), kw
    grey = ellipsoid().astype(np.float32) * 1000 - 200  # default iso: the middle of the range
    img = voxrig.render(grey, size=(48, 48))
    assert abs(img[24, 24, :3].astype(int) - img[1, 1, :3].astype(int)).sum() > 60


# ---- threads, the GIL and Ctrl-C ------------------------------------------------------------------

def test_two_threads_skeletonise_at_once():
    m = ellipsoid((41, 49, 65), (16, 20, 28))
    ref = voxrig.skeleton(m).nodes
    out, errors = [None, None], []

    def work(i):
        try:
            for _ in range(3):
                out[i] = voxrig.skeleton(m).nodes
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for o in out:
        assert np.array_equal(o, ref)


def test_the_gil_is_released_during_a_heavy_call():
    m = ellipsoid((96, 96, 96), (44, 44, 44))
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    th = threading.Thread(target=ticker)
    th.start()
    t0 = time.perf_counter()
    for _ in range(3):
        voxrig.distance(m, metric="euclidean")
    t1 = time.perf_counter()
    stop.set()
    th.join()
    during = [t for t in ticks if t0 <= t <= t1]
    assert len(during) >= 5, "the ticker thread did not run while voxrig worked"


def test_ctrl_c_interrupts_a_heavy_call():
    m = np.ones((160, 160, 160), bool)
    timer = threading.Timer(0.05, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        for _ in range(200):
            voxrig.skeleton(m, lossless=True)
    assert time.perf_counter() - t0 < 5


# ---- bad input ----------------------------------------------------------------------------------

def test_bad_arrays_are_clear_python_errors():
    with pytest.raises(ValueError, match="3-D"):
        voxrig.skeleton(np.ones((4, 4), bool))
    with pytest.raises(ValueError, match="3-D"):
        voxrig.distance(np.ones((2, 3, 4, 5), np.uint8))
    with pytest.raises(ValueError, match="C-contiguous"):
        voxrig.distance(np.ones((4, 5, 6), np.uint8).transpose(2, 1, 0))
    with pytest.raises(TypeError, match="unsupported dtype"):
        voxrig.distance(np.ones((4, 4, 4), np.complex64))
    with pytest.raises(TypeError, match="big-endian"):
        voxrig.distance(np.ones((4, 4, 4), ">i2"))
    assert voxrig.distance(np.ones((4, 4, 4), "<i2")).max() > 0  # little endian is native
    with pytest.raises(TypeError, match="NumPy array"):
        voxrig.distance([[[1]]])
    with pytest.raises(ValueError, match="spacing"):
        voxrig.distance(np.ones((4, 4, 4), bool), spacing=(1, 1))
    with pytest.raises(ValueError, match="spacing"):
        voxrig.distance(np.ones((4, 4, 4), bool), spacing=(1, 0, 1))
    with pytest.raises(voxrig.InvalidData, match="empty"):
        voxrig.skeleton(np.zeros((4, 4, 4), bool))
    with pytest.raises(voxrig.InvalidArgument, match="thinness"):
        voxrig.skeleton(ellipsoid(), thinness=-1)
    with pytest.raises(voxrig.InvalidArgument, match="metric"):
        voxrig.distance(ellipsoid(), metric="manhattan")


def test_wide_integer_arrays_are_masks():
    m = ellipsoid().astype(np.int64) * 7
    assert np.array_equal(voxrig.distance(m), voxrig.distance(m > 0))


def test_file_errors_are_os_errors_and_data_errors(tmp_path):
    with pytest.raises(OSError, match="no such file"):
        voxrig.read(tmp_path / "missing.nrrd")
    (tmp_path / "bad.nrrd").write_bytes(b"NRRD0004\ntype: float\n")
    with pytest.raises(voxrig.InvalidData):
        voxrig.read(tmp_path / "bad.nrrd")
    with pytest.raises(voxrig.IoError):
        voxrig.read_tree(tmp_path / "missing.json")


def test_the_memory_budget_is_a_memory_error():
    old = voxrig.memory_budget()
    try:
        voxrig.set_memory_budget(1 << 20)
        with pytest.raises(MemoryError):
            voxrig.distance(np.ones((128, 128, 128), bool), metric="euclidean")
    finally:
        voxrig.set_memory_budget(old)


def test_a_geometry_object_is_the_same_as_the_keywords(tmp_path):
    g = voxrig.Geometry(spacing=(0.5, 0.75, 2.0), origin=(1, 2, 3))
    m = ellipsoid()
    assert np.array_equal(voxrig.distance(m, metric="euclidean", geometry=g),
                          voxrig.distance(m, metric="euclidean", spacing=(0.5, 0.75, 2.0), origin=(1, 2, 3)))
    voxrig.write(tmp_path / "g.nrrd", m.astype(np.uint8), geometry=g)
    back = voxrig.Geometry.of(voxrig.read(tmp_path / "g.nrrd"))
    assert back.spacing == g.spacing and back.origin == g.origin
    with pytest.raises(ValueError, match="not both"):
        voxrig.distance(m, geometry=g, spacing=(1, 1, 1))
    with pytest.raises(ValueError, match="view"):
        voxrig.render(m, view=30)


def test_write_then_read_keeps_the_geometry(tmp_path):
    a = (np.arange(4 * 5 * 6, dtype=np.int16).reshape(4, 5, 6) - 50)
    voxrig.write(tmp_path / "a.nrrd", a, spacing=(0.5, 0.75, 2.5), origin=(1, 2, 3))
    v = voxrig.read(tmp_path / "a.nrrd")
    assert np.array_equal(v.array, a) and v.spacing == (0.5, 0.75, 2.5) and v.origin == (1, 2, 3)


def _cells(n=40, cells=24, seed=3):
    rng = np.random.default_rng(seed)
    z, y, x = np.indices((n, n - 4, n + 4))
    seeds = rng.random((cells, 3)) * z.shape
    d = np.full(z.shape, np.inf)
    lab = np.zeros(z.shape, np.uint16)
    for i, s in enumerate(seeds):
        dd = (z - s[0]) ** 2 + (y - s[1]) ** 2 + (x - s[2]) ** 2
        m = dd < d
        d[m], lab[m] = dd[m], 10 + 3 * i
    lab[(x - 22) ** 2 + (y - 18) ** 2 + (z - 20) ** 2 > 18 ** 2] = 0
    return lab


def test_skeleton_labels_equals_each_label_alone_and_the_cli(tmp_path):
    lab = _cells()
    trees = voxrig.skeleton_labels(lab, spacing=(0.9, 0.9, 1.6))
    present = sorted(int(v) for v in np.unique(lab) if v)
    assert sorted(trees) == present
    for l in present[:6]:
        alone = voxrig.skeleton(lab, label=l, spacing=(0.9, 0.9, 1.6))
        assert np.array_equal(trees[l].nodes, alone.nodes), l
    voxrig.write(tmp_path / "lab.nrrd", lab, spacing=(0.9, 0.9, 1.6))
    j = cli("skeleton", tmp_path / "lab.nrrd", "--all-labels", "-o", tmp_path / "out")
    assert j["labels"] == len(present)
    t = voxrig.read_tree(tmp_path / "out" / f"label_{present[3]}.json")
    assert np.array_equal(t.nodes, trees[present[3]].nodes)
    some = voxrig.skeleton_labels(lab, only=f"{present[0]},{present[1]}-{present[2]}", rig=True)
    assert sorted(some) == present[:3] and all(some[l].is_rig for l in some)
    with pytest.raises(voxrig.InvalidArgument, match="not in the volume"):
        voxrig.skeleton_labels(lab, only=[1, 2])
    with pytest.raises(voxrig.InvalidArgument, match="float32"):
        voxrig.skeleton_labels(lab.astype(np.float32))
    with pytest.raises(voxrig.InvalidArgument, match="more than 5 labels"):
        voxrig.skeleton_labels(lab, max_labels=5)


def test_label_centerlines_write_the_swc_the_cli_writes(tmp_path):
    lab = _cells()
    voxrig.write(tmp_path / "lab.nrrd", lab, spacing=(0.9, 0.9, 1.6))
    lines = voxrig.skeleton_labels(lab, spacing=(0.9, 0.9, 1.6), centerline=True, dust=50)
    dense = voxrig.skeleton_labels(lab, spacing=(0.9, 0.9, 1.6))
    assert set(lines) <= set(dense) and sum(len(t.nodes) for t in lines.values()) < sum(len(t.nodes) for t in dense.values())
    cli("skeleton", tmp_path / "lab.nrrd", "--all-labels", "--format", "swc", "--dust", "50", "-o", tmp_path / "swc")
    for l, t in lines.items():
        t.to_swc(tmp_path / "py.swc")
        body = lambda p: [x for x in open(p) if not x.startswith("#")]
        assert body(tmp_path / "py.swc") == body(tmp_path / "swc" / f"label_{l}.swc"), l
    with pytest.raises(voxrig.InvalidArgument, match="lossless"):
        voxrig.skeleton_labels(lab, centerline=True, lossless=True)
    with pytest.raises(voxrig.InvalidArgument, match="dust"):
        voxrig.skeleton_labels(lab, centerline=True, dust=-1)


def test_compress_keeps_labels_in_their_type():
    for dtype in (np.uint8, np.uint16, np.int32):
        lab = (_cells() % 200).astype(dtype)
        z = voxrig.compress(lab, spacing=(0.7, 0.7, 2.0))
        back = voxrig.decompress(z)
        assert back.array.dtype == dtype and np.array_equal(back.array, lab)
        assert back.spacing == (0.7, 0.7, 2.0)
        assert len(z) < lab.nbytes / 20
    mask = (_cells() > 0).astype(np.uint8)
    assert np.array_equal(voxrig.decompress(voxrig.compress(mask)).array, mask)
    obj = voxrig.decompress(voxrig.compress(_cells(), label=13))
    assert obj.array.dtype == np.uint8 and np.array_equal(obj.array, (_cells() == 13).astype(np.uint8))
    with pytest.raises(voxrig.InvalidData):
        voxrig.decompress(b"\x89VXS\r\n\x1a\n" + bytes(20))


def test_previews_are_the_full_regrowth_at_every_levelth_voxel():
    lab = _cells()
    grey = (lab * 37 + 5).astype(np.int16) * (lab > 0)
    for metric, spacing in (("chamfer", (1.0, 1.0, 1.0)), ("euclidean", (0.5, 0.5, 0.8))):
        tree = voxrig.skeleton(voxrig.Volume((lab > 0).astype(np.uint8), spacing=spacing), lossless=True, metric=metric)
        joint = next(j["name"] for j in tree.joints() if j["kind"] in ("branch", "bend"))
        posed = tree.pose({"format": "voxrig-pose", "rotations": [{"joint": joint, "axis": [0, 0, 1], "angle": 35}]})
        rest = voxrig.Volume(grey, spacing=spacing)
        ball = "euclidean" if metric == "euclidean" else "chamfer"
        ro = tree.rest_object(ball=ball)
        full, mask = posed.regrow_values(rest)
        again, _ = posed.regrow_values(rest, rest_object=ro)
        assert np.array_equal(full.array, again.array)
        for level in (2, 4):
            values, coarse = posed.regrow_values(rest, level=level, rest_object=ro)
            assert coarse.spacing == tuple(level * s for s in spacing) and coarse.origin == mask.origin
            assert np.array_equal(coarse.array, mask.array[::level, ::level, ::level]), (metric, level)
            assert np.array_equal(values.array, full.array[::level, ::level, ::level]), (metric, level)
            assert np.array_equal(posed.regrow(ball=ball, level=level).array, coarse.array)
            assert coarse.array.sum() > 10
    with pytest.raises(voxrig.InvalidArgument):
        posed.regrow(ball=ball, level=0)
    with pytest.raises(voxrig.InvalidArgument):
        posed.regrow_values(rest, rest_object=voxrig.Volume(np.zeros((3, 3, 3), np.uint8)))


def test_regrow_values_labels_never_blend():
    lab = _cells()
    tree = voxrig.skeleton((lab > 0).astype(np.uint8), lossless=True)
    same, _ = tree.regrow_values(voxrig.Volume(lab), labels=True)
    assert np.array_equal(same.array, lab)
    # Turn the limb below a joint: trilinear sampling would make values no label has; the label
    # mode gives only labels of the input.
    joint = next(j["name"] for j in tree.joints() if j["kind"] in ("branch", "bend"))
    t2 = tree.pose({"format": "voxrig-pose", "rotations": [{"joint": joint, "axis": [0, 0, 1], "angle": 35}]})
    moved, _ = t2.regrow_values(voxrig.Volume(lab), labels=True)
    assert set(np.unique(moved.array)) <= set(np.unique(lab))
    assert not np.array_equal(moved.array, lab)
    with pytest.raises(voxrig.InvalidArgument):
        t2.regrow_values(voxrig.Volume(lab), forward=True, labels=True)
