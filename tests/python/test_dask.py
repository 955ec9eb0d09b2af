"""voxrig.dask on a LocalCluster of two worker processes: equal to the in-memory calls, whatever the
chunking; frames written all or nothing, a worker killed mid-run included; bad input refused.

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

dask = pytest.importorskip("dask", reason="voxrig.dask needs Debian's python3-dask (scripts/setup.sh --test)")
import dask.array as da  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402

import voxrig  # noqa: E402
import voxrig.dask as vd  # noqa: E402

CLI = os.environ.get("VOXRIG_CLI", "voxrig")


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def blobs(shape=(40, 50, 60), seed=1, sigma=3.0, level=0.5):
    """Seeded random blobs, indexed [z, y, x], touching the grid's faces."""
    rng = np.random.default_rng(seed)
    return ndi.gaussian_filter(rng.random(shape), sigma) > level


def ball(shape=(33, 35, 37), r=15.5):
    z, y, x = np.indices(shape)
    c = [(s - 1) / 2 for s in shape]
    return (z - c[0]) ** 2 + (y - c[1]) ** 2 + (x - c[2]) ** 2 <= r * r


def same_tree(a, b):
    assert len(a) == len(b)
    assert np.array_equal(a.nodes, b.nodes)
    assert a.total_weight == b.total_weight
    assert a.object_voxels == b.object_voxels and a.roots == b.roots and a.metric == b.metric


# ---- distance: exact whatever the chunking ------------------------------------------------------------

CHUNKINGS = [
    (10, 13, 16),                    # 64 chunks
    (40, 50, 60),                    # one chunk
    (3, 25, 64),                     # thin slabs, x whole
    ((5, 20, 15), (50,), (10, 1, 9, 40)),  # irregular, a one-voxel chunk among them
]


@pytest.mark.parametrize("chunks", CHUNKINGS)
@pytest.mark.parametrize("metric", ["euclidean", "chamfer"])
@pytest.mark.parametrize("spacing", [(1, 1, 1), (0.7, 1.0, 1.9)])
def test_distance_equals_the_in_memory_one(client, chunks, metric, spacing):
    a = blobs()
    # relax_edge=None: the chamfer rounds relax these chunks themselves, not merged ones.
    got = vd.distance(da.from_array(a, chunks=chunks), metric=metric, spacing=spacing, relax_edge=None)
    assert isinstance(got, da.Array) and got.chunks == da.from_array(a, chunks=chunks).chunks
    got = got.compute()
    ref = voxrig.distance(a, metric=metric, spacing=spacing)
    assert got.dtype == ref.dtype
    assert np.array_equal(got, ref)  # bit for bit
    if metric == "chamfer" and chunks == (10, 13, 16):
        assert vd.last_run["rounds"] >= 3  # the distances crossed chunks


def test_a_ball_much_wider_than_its_chunks(client):
    a = ball((41, 41, 41), 19.5)
    x = da.from_array(a, chunks=9)  # radius 19.5 voxels: distances cross two or three chunks
    for metric in ("chamfer", "euclidean"):
        assert np.array_equal(vd.distance(x, metric=metric, relax_edge=None).compute(), voxrig.distance(a, metric=metric))
    # merged into blocks of 16 for the rounds (fewer tasks), and back to the input's chunks
    d = vd.distance(x, relax_edge=16)
    assert vd.last_run["rounds"] >= 2 and d.chunks == x.chunks
    assert np.array_equal(d.compute(), voxrig.distance(a))
    assert np.array_equal(vd.distance(x, metric="euclidean", spacing=(0.5, 0.5, 0.5)).compute(),
                          ndi.distance_transform_edt(np.pad(a, 1), sampling=0.5)[1:-1, 1:-1, 1:-1].astype(np.float32))


def test_chamfer_rounds_relaxed_every_block_twice(monkeypatch):
    """The bug: the round's flags were computed after its values were persisted, so every block ran
    twice. Counted on Dask's synchronous scheduler: one relaxation a dirty block and round."""
    calls = []
    start, relax = vd._start_block, vd._round_block
    monkeypatch.setattr(vd, "_start_block", lambda *a: calls.append(1) or start(*a))
    monkeypatch.setattr(vd, "_round_block", lambda *a: calls.append(1) or relax(*a))
    a = ball((48, 48, 48), 20)
    with dask.config.set(scheduler="sync"):
        d = vd.distance(da.from_array(a, chunks=12), metric="chamfer", relax_edge=None)
        assert np.array_equal(d.compute(), voxrig.distance(a))
    assert len(calls) == vd.last_run["block_relaxations"]


def test_blocks_that_cap_the_euclidean_passes(client):
    a = blobs((30, 40, 50), seed=4)
    x = da.from_array(a, chunks=(8, 8, 8))
    ref = voxrig.distance(a, metric="euclidean", spacing=(1.2, 0.8, 1.0))
    # By default passes x and y run on xy slabs and hand pass z 4-byte steps.
    got = vd.distance(x, metric="euclidean", spacing=(1.2, 0.8, 1.0))
    assert vd.last_run["passes"] == 2 and np.array_equal(got.compute(), ref)
    # Slabs of 3 planes (and z columns of 8 x 3 voxels) under a small cap: still bit for bit.
    got = vd.distance(x, metric="euclidean", spacing=(1.2, 0.8, 1.0), block_bytes=5 * 40 * 50 * 3)
    assert vd.last_run["passes"] == 2 and np.array_equal(got.compute(), ref)
    # Slabs of one plane, and z columns narrower than the input's chunks (6 x 8 voxels).
    got = vd.distance(x, metric="euclidean", spacing=(1.2, 0.8, 1.0), block_bytes=12000)
    assert vd.last_run["passes"] == 2 and got.chunks == x.chunks and np.array_equal(got.compute(), ref)
    got = vd.distance(x, metric="euclidean", spacing=(1.2, 0.8, 1.0), block_bytes=5 * 40 * 50 - 1)
    assert vd.last_run["rechunks"] == 3  # a whole xy slab does not fit: x and y passes apart
    assert np.array_equal(got.compute(), ref)


def test_segmentation_rules_match(client):
    rng = np.random.default_rng(3)
    g = ndi.gaussian_filter(rng.random((24, 26, 28)).astype(np.float32), 2)
    x = da.from_array(g, chunks=7)
    t = float(np.quantile(g, 0.6))
    assert np.array_equal(vd.distance(x, threshold=t).compute(), voxrig.distance(g, threshold=t))
    lab = (g > t).astype(np.int16) * 3
    assert np.array_equal(vd.distance(da.from_array(lab, chunks=9), label=3).compute(), voxrig.distance(lab, label=3))
    # The default rule (> 0) on 1-byte arrays, which the blocks read as they are: uint8 values above
    # 1 are object, int8 negatives are background.
    u8 = (rng.integers(0, 4, g.shape) * (g > t)).astype(np.uint8)
    i8 = np.where(g > t, 1, -1).astype(np.int8) * rng.integers(1, 100, g.shape).astype(np.int8)
    for a in (u8, i8, u8.astype(bool)):
        for metric in ("chamfer", "euclidean"):
            got = vd.distance(da.from_array(a, chunks=(7, 9, 28)), metric=metric).compute()
            assert np.array_equal(got, voxrig.distance(a, metric=metric)), (a.dtype, metric)


# ---- skeleton: the same tree -----------------------------------------------------------------------------

@pytest.mark.parametrize("metric,spacing,lossless", [
    ("chamfer", (1, 1, 1), False),
    ("chamfer", (1, 1, 1), True),
    ("chamfer", (0.6, 1.0, 1.4), False),
    ("euclidean", (1, 1, 1), False),
    ("euclidean", (0.6, 1.0, 1.4), False),
])
def test_skeleton_equals_the_in_memory_one(client, metric, spacing, lossless):
    a = blobs(seed=2)
    ref = voxrig.skeleton(a, metric=metric, spacing=spacing, lossless=lossless)
    for chunks in ((10, 13, 16), ((5, 20, 15), (50,), (10, 1, 9, 40))):
        got = vd.skeleton(da.from_array(a, chunks=chunks), metric=metric, spacing=spacing, lossless=lossless,
                          relax_edge=None)
        same_tree(got, ref)
    assert vd.last_run["blocks"] > 1


def test_skeleton_of_the_insect_across_many_chunks(client, tmp_path):
    path = tmp_path / "insect.nrrd"
    subprocess.run([CLI, "generate", "insect", "-o", str(path), "-q"], check=True)
    v = voxrig.read(path)
    got = vd.skeleton(da.from_array(v.array, chunks=24), relax_edge=None, thinness=2.2, alpha=0.8, spacing=v.spacing)
    subprocess.run([CLI, "skeleton", str(path), "--thinness", "2.2", "--alpha", "0.8", "-o", str(tmp_path / "t.json"),
                    "-q"], check=True)
    same_tree(got, voxrig.read_tree(tmp_path / "t.json"))  # the CLI's tree, through its file
    # a lossless skeleton regrows the object exactly
    lossless = vd.skeleton(da.from_array(v.array, chunks=24), lossless=True, relax_edge=None)
    assert np.array_equal(lossless.regrow().array, (v.array > 0).astype(np.uint8))


def test_a_tree_survives_pickling():
    import pickle

    t = voxrig.skeleton(ball())
    back = pickle.loads(pickle.dumps(t))
    same_tree(back, t)


# ---- frames on the workers ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """The insect (upsampled twice, so a frame takes a while), its tree and a 41-frame animation."""
    d = tmp_path_factory.mktemp("rig")
    subprocess.run([CLI, "generate", "insect", "-o", str(d / "insect.nrrd"), "-q"], check=True)
    v = voxrig.read(d / "insect.nrrd")
    big = np.ascontiguousarray(np.kron(v.array, np.ones((2, 2, 2), np.uint8)))
    tree = voxrig.skeleton(big)
    tree.to_json(d / "tree.json")
    leg = [j["name"] for j in tree.joints() if j["kind"] == "bend"][0]
    anim = d / "anim.json"
    anim.write_text(json.dumps({"format": "voxrig-animation", "version": 1, "fps": 20, "keyframes": [
        {"time": 0, "pose": {}},
        {"time": 2.0, "pose": {"rotations": [{"joint": leg, "axis": [1, 0, 0], "angle": 50}]}}]}))
    return d, tree, anim


def test_animate_writes_what_the_cli_writes(client, rig, tmp_path):
    d, tree, anim = rig
    frames = vd.animate(tree, anim, tmp_path / "dask", format="nrrd")
    assert len(frames) == 41 and all(os.path.isfile(f) for f in frames)
    subprocess.run([CLI, "animate", str(d / "tree.json"), "--anim", str(anim), "-o", str(tmp_path / "cli"),
                    "--format", "nrrd", "-q"], check=True)
    for f in (1, 20, 41):
        name = f"frame_{f:04d}.nrrd"
        assert np.array_equal(voxrig.read(tmp_path / "dask" / name).array, voxrig.read(tmp_path / "cli" / name).array)
    assert sorted(os.listdir(tmp_path / "dask")) == sorted(os.listdir(tmp_path / "cli"))  # no staging left


def test_render_frames(client, rig, tmp_path):
    d, tree, anim = rig
    short = tmp_path / "short.json"
    short.write_text(anim.read_text().replace('"fps": 20', '"fps": 2'))  # 5 frames
    pngs = vd.render_frames(tree, short, tmp_path / "png", size=(96, 64), view=(30, 20))
    assert len(pngs) == 5
    with open(pngs[0], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    # The same picture as the frame rendered here.
    vd._voxrig._Clip(tree, str(short)).render_frame(4, str(tmp_path / "here.png"), False, "shaded", 96, 64, 30.0, 20.0)
    assert (tmp_path / "here.png").read_bytes() == open(pngs[4], "rb").read()


def test_a_worker_killed_mid_animate_leaves_no_partial_frame(rig, tmp_path):
    d, tree, anim = rig
    out = tmp_path / "frames"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        pids = c.run(os.getpid)
        result = {}

        def run():
            try:
                result["frames"] = vd.animate(tree, anim, out, format="nii")
            except BaseException as e:  # noqa: BLE001
                result["error"] = e

        t = threading.Thread(target=run)
        t.start()
        # Kill one worker once frames are being written (at least one done, the run not finished).
        deadline = time.time() + 60
        killed = False
        while time.time() < deadline and t.is_alive():
            staged = [n for n in os.listdir(out) if n.startswith(".voxrig-frames-")] if out.exists() else []
            if staged and any(n.startswith("frame_") for n in os.listdir(out / staged[0])):
                os.kill(next(iter(pids.values())), signal.SIGKILL)
                killed = True
                break
            time.sleep(0.005)
        t.join(120)
        assert killed, "the run ended before a worker could be killed"
        assert "error" not in result, result.get("error")
    frames = result["frames"]
    assert len(frames) == 41
    assert sorted(os.listdir(out)) == [f"frame_{f:04d}.nii.gz" for f in range(1, 42)]  # no staging, no temp file
    clip = vd._voxrig._Clip(tree, str(anim))
    for f in (0, 20, 40):
        assert np.array_equal(voxrig.read(frames[f]).array, clip.tree(f).regrow().array)


def test_a_failed_animate_leaves_no_folder(client, rig, tmp_path):
    d, tree, anim = rig
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "voxrig-animation", "version": 1, "keyframes": [{"time": 0, "pose": '
                   '{"rotations": [{"joint": "bend_999999", "axis": [1, 0, 0], "angle": 5}]}}]}')
    with pytest.raises(ValueError, match="999999"):
        vd.animate(tree, bad, tmp_path / "never")
    assert not (tmp_path / "never").exists()


# ---- Zarr ----------------------------------------------------------------------------------------

def test_zarr_round_trip_keeps_the_geometry(client, tmp_path):
    a = blobs((20, 22, 24), seed=5)
    vd.to_zarr(da.from_array(a, chunks=8), tmp_path / "m.zarr", spacing=(0.5, 0.6, 0.7), origin=(1, 2, 3))
    x, g = vd.from_zarr(tmp_path / "m.zarr")
    assert x.chunks[0][0] == 8 and g.spacing == (0.5, 0.6, 0.7) and g.origin == (1.0, 2.0, 3.0)
    got = vd.skeleton(x, geometry=g, metric="euclidean")
    same_tree(got, voxrig.skeleton(a, geometry=g, metric="euclidean"))


def test_a_hostile_zarr_store_is_refused_at_once(tmp_path):
    import zarr

    with pytest.raises(OSError, match="cannot open it as a Zarr array"):
        vd.from_zarr(tmp_path / "missing.zarr")
    z = zarr.open(str(tmp_path / "bad.zarr"), mode="w", shape=(4, 4, 4), dtype="u1")
    for key, value, message in (("voxrig:spacing", [1, -2], "spacing"), ("voxrig:spacing", [1, 0, 1], "positive"),
                                ("voxrig:spacing", "abc", "malformed"), ("voxrig:origin", [0, "x", 0], "malformed"),
                                ("voxrig:direction", [[1, 0], [0, 1]], "malformed")):
        z.attrs.clear()
        z.attrs[key] = value
        with pytest.raises(ValueError, match=message):
            vd.from_zarr(tmp_path / "bad.zarr")
    zarr.open_group(str(tmp_path / "g.zarr"), mode="w")
    with pytest.raises(ValueError, match="group"):
        vd.from_zarr(tmp_path / "g.zarr")


# ---- bad input -------------------------------------------------------------------------------------

def test_bad_input_is_refused_with_clear_errors(client):
    a = blobs((10, 11, 12))
    with pytest.raises(TypeError, match="dask.array"):
        vd.distance(a)
    with pytest.raises(ValueError, match="3-D"):
        vd.distance(da.zeros((4, 5), chunks=2))
    with pytest.raises(ValueError, match="3-D"):
        vd.skeleton(da.zeros((2, 4, 5, 6), chunks=2))
    x = da.from_array(np.arange(1000).reshape(10, 10, 10), chunks=5)
    with pytest.raises(ValueError, match="compute_chunk_sizes"):
        vd.distance(x[x[:, 0, 0] > 300])
    with pytest.raises(TypeError, match="unsupported dtype"):
        vd.distance(da.from_array(np.zeros((4, 4, 4), np.complex64), chunks=2))
    with pytest.raises(ValueError, match="spacing"):
        vd.distance(da.from_array(a, chunks=4), spacing=(1, 1))
    with pytest.raises(ValueError, match="positive"):
        vd.distance(da.from_array(a, chunks=4), spacing=(1, 0, 1))
    with pytest.raises(ValueError, match="lossless"):
        vd.skeleton(da.from_array(a, chunks=4), metric="euclidean", lossless=True)
    with pytest.raises(ValueError, match="thinness"):
        vd.skeleton(da.from_array(a, chunks=4), thinness=9)
    with pytest.raises(ValueError, match="alpha"):
        vd.skeleton(da.from_array(a, chunks=4), alpha=2)
    with pytest.raises(ValueError, match="empty"):
        vd.skeleton(da.zeros((6, 6, 6), chunks=3, dtype=np.uint8))
    with pytest.raises(ValueError, match="metric"):
        vd.distance(da.from_array(a, chunks=4), metric="manhattan")
    with pytest.raises(ValueError, match="relax_edge"):
        vd.distance(da.from_array(a, chunks=4), relax_edge=0)
    with pytest.raises(TypeError, match="big-endian"):
        vd.distance(da.from_array(a.astype(">u2"), chunks=4))


def test_label_centerlines_are_the_same_swc_bytes_for_any_chunks(client, tmp_path):
    # A 256^3 neurite map (long labels crossing many chunks, somata, specks): 128^3 and 256^3
    # chunks, and an irregular chunking, against the in-memory call and the CLI's files.
    subprocess.run([CLI, "generate", "neurites", "--size", "256", "--cells", "120", "--seed", "9", "-o",
                    str(tmp_path / "n.nrrd"), "-q"], check=True)
    subprocess.run([CLI, "skeleton", str(tmp_path / "n.nrrd"), "--all-labels", "--format", "swc", "--dust", "20", "-o",
                    str(tmp_path / "cli"), "-q"], check=True)
    v = np.asarray(voxrig.read(tmp_path / "n.nrrd"))
    mem = voxrig.skeleton_labels(v, centerline=True, dust=20)
    body = lambda p: [x for x in open(p) if not x.startswith("#")]
    for chunks in (128, 256, ((100, 156), (30, 226), (256,))):
        why = {}
        got = vd.skeleton_labels(da.from_array(v, chunks=chunks), dust=20, skipped=why)
        assert sorted(got) == sorted(mem), chunks
        assert all(r.startswith("dust") for r in why.values())
        for label in list(mem)[::7]:
            got[label].to_swc(tmp_path / "d.swc")
            mem[label].to_swc(tmp_path / "m.swc")
            assert open(tmp_path / "d.swc", "rb").read() == open(tmp_path / "m.swc", "rb").read(), (chunks, label)
            assert body(tmp_path / "d.swc") == body(tmp_path / "cli" / f"label_{label}.swc"), (chunks, label)
    some = vd.skeleton_labels(da.from_array(v, chunks=128), only=f"{min(mem)},{min(mem) + 1}-{min(mem) + 3}")
    assert set(some) <= {min(mem), min(mem) + 1, min(mem) + 2, min(mem) + 3} and min(mem) in some
    with pytest.raises(voxrig.InvalidArgument, match="not in the volume"):
        vd.skeleton_labels(da.from_array(v, chunks=128), only=[10 ** 6])
    with pytest.raises(voxrig.InvalidArgument, match="integer labels"):
        vd.skeleton_labels(da.from_array(v.astype(np.float32), chunks=128))
    with pytest.raises(voxrig.InvalidArgument, match="lossless"):
        vd.skeleton_labels(da.from_array(v, chunks=128), lossless=True)
