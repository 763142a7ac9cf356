"""Reading and writing PCD files in the mOSD layout: fields ``label x y z rgba``, binary_compressed.

The Object Segmentation Database (and our modified copy, mOSD) stores each scene as an organised
640x480 cloud in the camera's optical frame, with a ground-truth ``label`` per point and the colour
packed into a 32-bit ``rgba`` (``0xAARRGGBB``). :func:`write_pcd` writes the same layout, so scenes
rendered by the simulator (with their ground-truth mask as labels) can be saved, shared and read back
by ``pbd bench segment`` and ``pbd segmenter train`` like any mOSD scene.

Reading goes through pypcd4; every failure becomes a :class:`pbd.errors.DatasetError` naming the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pbd.cloud import PointCloud
from pbd.errors import DatasetError
from pbd.geometry import quaternion_from_matrix

FIELDS = ("label", "x", "y", "z", "rgba")
"""The fields :func:`write_pcd` writes, in this order (the mOSD layout)."""

ALPHA = 255
"""Alpha written into the packed ``rgba`` (mOSD itself stores 0; readers ignore it)."""

IDENTITY_VIEWPOINT = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
"""PCD's VIEWPOINT: translation (x, y, z) then quaternion (w, x, y, z) of the sensor in the cloud frame."""


def read_pcd(path: str | Path, frame: str = "sensor") -> PointCloud:
    """Load a PCD file as a :class:`PointCloud`.

    A file with ``height > 1`` (and ``width * height`` points) is returned organised, ``(H, W, 3)``;
    otherwise ``(N, 3)``. ``labels`` is an int64 array of the same leading shape when the file has a
    ``label`` field, else None. Colours come from a packed ``rgba`` (uint) or ``rgb`` (uint or the
    PCL float-packed form) field; grey (128) when the file has none. ``meta`` holds the source path
    and the file's VIEWPOINT. The frame name is ``frame``: PCD does not record it (mOSD clouds are
    in the camera's optical frame: +z forward, +x right, +y down).
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(str(path), "file not found" if not path.exists() else "not a file")
    try:
        # lazy: pypcd4 is needed only when a PCD file is read or written
        import pypcd4

        pcd = pypcd4.PointCloud.from_path(path)
        data = pcd.pc_data
        meta = pcd.metadata
    except Exception as exc:  # pypcd4 raises ValueError, RuntimeError, pydantic errors, lzf errors...
        raise DatasetError(str(path), f"not a readable PCD file ({type(exc).__name__}: {exc})") from exc

    names = data.dtype.names or ()
    missing = [f for f in ("x", "y", "z") if f not in names]
    if missing:
        raise DatasetError(str(path), f"PCD file lacks the field(s) {', '.join(missing)}; it has {', '.join(names)}")
    n_points = len(data)
    if n_points != meta.width * meta.height:
        raise DatasetError(
            str(path), f"PCD header says {meta.width}x{meta.height} points but the file holds {n_points}"
        )
    shape: tuple[int, ...] = (meta.height, meta.width) if meta.height > 1 else (n_points,)

    xyz = np.stack([data["x"], data["y"], data["z"]], axis=-1).astype(np.float32, copy=False)
    xyz[~np.isfinite(xyz).all(axis=1)] = np.nan  # one invalid coordinate makes the point invalid
    rgb = _unpack_rgb(data, names, n_points)
    labels = data["label"].astype(np.int64).reshape(shape) if "label" in names else None
    return PointCloud(
        xyz_m=xyz.reshape(shape + (3,)),
        rgb=rgb.reshape(shape + (3,)),
        frame=frame,
        labels=labels,
        meta={"source": str(path), "viewpoint": tuple(float(v) for v in meta.viewpoint)},
    )


def write_pcd(cloud: PointCloud, path: str | Path, viewpoint: tuple[float, ...] | None = None) -> Path:
    """Write ``cloud`` as a binary_compressed PCD with the fields ``label x y z rgba``; return the path.

    Organised clouds keep their ``(H, W)`` layout, NaN points included. Points without labels get 0.
    ``viewpoint`` (tx, ty, tz, qw, qx, qy, qz) defaults to the camera pose when the cloud has a
    :class:`pbd.cloud.CameraInfo`, else to the cloud's ``meta['viewpoint']``, else identity.
    """
    # lazy: pypcd4 is needed only when a PCD file is read or written
    import pypcd4

    path = Path(path)
    shape = cloud.shape
    height, width = (shape[0], shape[1]) if len(shape) == 2 else (1, shape[0])
    n_points = height * width
    xyz = np.asarray(cloud.xyz_m, dtype=np.float32).reshape(n_points, 3)
    rgb = np.asarray(cloud.rgb, dtype=np.uint8).reshape(n_points, 3).astype(np.uint32)
    rgba = (np.uint32(ALPHA) << 24) | (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    if cloud.labels is None:
        labels = np.zeros(n_points, dtype=np.uint32)
    else:
        flat = np.asarray(cloud.labels).reshape(n_points)
        if flat.min(initial=0) < 0:
            raise ValueError("PCD labels are unsigned; the cloud has negative labels")
        labels = flat.astype(np.uint32)
    if viewpoint is None:
        viewpoint = _viewpoint_of(cloud)

    metadata = pypcd4.MetaData(
        fields=FIELDS,
        size=(4, 4, 4, 4, 4),
        type=("U", "F", "F", "F", "U"),
        count=(1, 1, 1, 1, 1),
        points=n_points,
        width=width,
        height=height,
        viewpoint=tuple(float(v) for v in viewpoint),
        data=pypcd4.Encoding.BINARY_COMPRESSED,
    )
    records = np.empty(n_points, dtype=metadata.build_dtype())
    records["label"] = labels
    records["x"], records["y"], records["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    records["rgba"] = rgba
    path.parent.mkdir(parents=True, exist_ok=True)
    pypcd4.PointCloud(metadata, records).save(path, encoding=pypcd4.Encoding.BINARY_COMPRESSED)
    return path


def _unpack_rgb(data: np.ndarray, names: tuple[str, ...], n_points: int) -> np.ndarray:
    for name in ("rgba", "rgb"):
        if name in names:
            packed = np.ascontiguousarray(data[name])
            if packed.dtype.kind == "f":  # PCL's float-packed colour: reinterpret the bits
                packed = packed.astype(np.float32).view(np.uint32)
            packed = packed.astype(np.uint32)
            return np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], axis=-1).astype(np.uint8)
    return np.full((n_points, 3), 128, dtype=np.uint8)


def _viewpoint_of(cloud: PointCloud) -> tuple[float, ...]:
    if cloud.camera is not None:
        pose = np.asarray(cloud.camera.base_from_camera, dtype=float)
        qx, qy, qz, qw = quaternion_from_matrix(pose[:3, :3])
        return (*pose[:3, 3].tolist(), qw, qx, qy, qz)
    viewpoint = cloud.meta.get("viewpoint")
    if viewpoint is not None and len(viewpoint) == 7:
        return tuple(float(v) for v in viewpoint)
    return IDENTITY_VIEWPOINT
