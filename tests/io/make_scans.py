"""Writes test scans with independent writers (pydicom, tifffile, numpy), never with voxrig.

usage: make_scans.py KIND OUT [args]
  ct-volume OUT.npy                 a synthetic CT (int16 HU, 40x32x12): air, soft tissue, bone
  dicom VOLUME.npy DIR [--uid U] [--missing K] [--mixed K] [--tilt] [--spacing SX,SY,SZ]
                                    one slice a file, names shuffled, positions along the normal
  tiff-multi VOLUME.npy OUT.tif     one multi-page TIFF (z pages)
  tiff-folder VOLUME.npy DIR [--mixed K]
  tiff-rgb OUT.tif
  nrrd-float OUT.nrrd [--nan N]     float32 ball with N NaN voxels
  nrrd-4d OUT.nrrd
  nrrd-spacing OUT.nrrd SPACING     uint8 ball with the given spacing along x
"""
import os
import random
import sys

import numpy as np

SPACING = (0.957, 0.957, 1.5)  # x, y, z (mm)
ORIGIN = (-120.0, -110.5, 35.25)


def ct_volume():
    z, y, x = np.mgrid[0:12, 0:32, 0:40]
    v = np.full(x.shape, -1000, np.int16)
    head = ((x - 20) / 16.0) ** 2 + ((y - 16) / 13.0) ** 2 + ((z - 6) / 7.0) ** 2 < 1
    v[head] = 40
    skull = head & ~(((x - 20) / 13.0) ** 2 + ((y - 16) / 10.0) ** 2 + ((z - 6) / 5.5) ** 2 < 1)
    v[skull] = 700 + (x[skull] * 7 + y[skull] * 3) % 400
    return v  # [z, y, x]


def orientation(tilt):
    if not tilt:
        return np.eye(3)
    a = np.radians(12.0)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])  # columns: axes


def write_dicom(vol, out, uid, missing=None, mixed=None, tilt=False, spacing=SPACING, bare=False, big_endian=False, rle=False):
    import pydicom
    from pydicom.dataset import Dataset, FileDataset, FileMetaDataset
    from pydicom.uid import ExplicitVRBigEndian, ExplicitVRLittleEndian, generate_uid

    os.makedirs(out, exist_ok=True)
    R = orientation(tilt)
    study = "1.2.826.0.1.3680043.8.498.1"
    order = list(range(vol.shape[0]))
    random.Random(5).shuffle(order)
    for n, k in enumerate(order):
        if missing is not None and k == missing:
            continue
        sl = vol[k]
        if mixed is not None and k == mixed:
            sl = np.zeros((sl.shape[0] + 2, sl.shape[1]), np.int16)
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = "1.2.840.10008.5.1.4.1.1.2"
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRBigEndian if big_endian else ExplicitVRLittleEndian
        ds = FileDataset(None, {}, file_meta=meta, preamble=b"\0" * 128)
        ds.SOPClassUID = meta.MediaStorageSOPClassUID
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.Modality = "CT"
        ds.PatientName = "Phantom^Test"
        ds.PatientID = "voxrig"
        ds.StudyInstanceUID = study
        ds.SeriesInstanceUID = uid
        ds.SeriesDescription = "synthetic head " + uid[-2:]
        ds.InstanceNumber = n + 1  # deliberately not the slice order
        pos = np.array(ORIGIN) + R @ np.array([0.0, 0.0, k * spacing[2]])
        ds.ImagePositionPatient = [f"{c:.6f}" for c in pos]
        ds.ImageOrientationPatient = [f"{c:.6f}" for c in list(R[:, 0]) + list(R[:, 1])]
        ds.PixelSpacing = [f"{spacing[1]}", f"{spacing[0]}"]  # row spacing (y), column spacing (x)
        ds.SliceThickness = f"{spacing[2]}"
        ds.Rows, ds.Columns = sl.shape
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated = 16
        ds.BitsStored = 16
        ds.HighBit = 15
        ds.PixelRepresentation = 0
        ds.RescaleIntercept = "-1024"
        ds.RescaleSlope = "1"
        ds.PixelData = (sl.astype(np.int32) + 1024).astype(">u2" if big_endian else "<u2").tobytes()
        ds.is_little_endian = not big_endian
        ds.is_implicit_VR = bare  # bare: a data set as old scanners wrote it, no preamble, no meta group
        if rle:  # encapsulated pixel data: RLE Lossless fragments
            from pydicom.uid import RLELossless
            ds.compress(RLELossless, (sl.astype(np.int32) + 1024).astype(np.uint16))
        if bare:
            ds.file_meta = FileMetaDataset()
            ds.preamble = None
        ds.save_as(os.path.join(out, f"IM{random.Random(n).randrange(10**6):06d}_{uid[-2:]}_{n}.dcm"),
                   write_like_original=bare)


def write_nrrd(path, arr, typ, spacing=(1, 1, 1), dims_extra=None):
    shape = list(arr.shape[::-1])  # x fastest
    with open(path, "wb") as f:
        hdr = ["NRRD0004", f"type: {typ}", f"dimension: {len(shape)}", "sizes: " + " ".join(map(str, shape)),
               "encoding: raw", "endian: little"]
        if len(shape) == 3:
            hdr.append("spacings: " + " ".join(map(str, spacing)))
        f.write(("\n".join(hdr) + "\n\n").encode())
        f.write(arr.tobytes())


def ball(n=16, r=6.0):
    z, y, x = np.mgrid[0:n, 0:n, 0:n]
    return ((x - n / 2) ** 2 + (y - n / 2) ** 2 + (z - n / 2) ** 2 < r * r)


def main():
    kind, args = sys.argv[1], sys.argv[2:]
    opt = {}
    pos = []
    i = 0
    while i < len(args):
        if args[i].startswith("--"):
            if args[i] in ("--tilt", "--bare", "--big-endian", "--rle"):
                opt[args[i][2:]] = True
                i += 1
                continue
            opt[args[i][2:]] = args[i + 1]
            i += 2
        else:
            pos.append(args[i])
            i += 1
    if kind == "ct-volume":
        np.save(pos[0], ct_volume())
    elif kind == "dicom":
        vol = np.load(pos[0])
        write_dicom(vol, pos[1], opt.get("uid", "1.2.826.0.1.3680043.8.498.2.11"),
                    int(opt["missing"]) if "missing" in opt else None,
                    int(opt["mixed"]) if "mixed" in opt else None, opt.get("tilt", False),
                    tuple(float(v) for v in opt["spacing"].split(",")) if "spacing" in opt else SPACING,
                    opt.get("bare", False), opt.get("big-endian", False), opt.get("rle", False))
    elif kind == "tiff-multi":
        import tifffile
        tifffile.imwrite(pos[1], np.load(pos[0]))
    elif kind == "tiff-folder":
        import tifffile
        vol = np.load(pos[0])
        os.makedirs(pos[1], exist_ok=True)
        for k in range(vol.shape[0]):
            sl = vol[k]
            if "mixed" in opt and k == int(opt["mixed"]):
                sl = np.zeros((sl.shape[0], sl.shape[1] + 3), sl.dtype)
            tifffile.imwrite(os.path.join(pos[1], f"slice_{k:03d}.tif"), sl)
    elif kind == "tiff-rgb":
        import tifffile
        tifffile.imwrite(pos[0], np.zeros((8, 9, 3), np.uint8), photometric="rgb")
    elif kind == "nrrd-float":
        v = ball().astype(np.float32)
        n = int(opt.get("nan", 0))
        flat = v.reshape(-1)
        for k in range(n):
            flat[100 + 37 * k] = np.nan
        write_nrrd(pos[0], v, "float")
    elif kind == "nrrd-4d":
        write_nrrd(pos[0], np.zeros((2, 4, 5, 6), np.uint8), "uint8")
    elif kind == "nrrd-spacing":
        write_nrrd(pos[0], ball().astype(np.uint8), "uint8", spacing=(float(pos[1]), 1, 1))
    else:
        raise SystemExit("unknown kind " + kind)


if __name__ == "__main__":
    main()
