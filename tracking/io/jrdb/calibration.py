"""JRDB calibration (``calibration/{defaults,cameras,lidars}.yaml``).

Frames: each velodyne's sensor frame (x forward, y left, z up) and the robot's base frame (same
axes) in which JRDB's 3D labels live. ``defaults.yaml`` gives lidar -> base as
``p_base = Rz(theta) (p - t)`` (rotation about z only, as JRDB's toolkit applies it);
``lidars.yaml`` (JRDB 2022) repeats it as 4x4 ``lidar2ego`` matrices.

The stitched 360 panorama is modelled as a cylinder around the base frame's z axis
(``tracking.geometry.projection.CylindricalCamera``): its width/height come from
``defaults.yaml``, its vertical focal length and centre row from ``cameras.yaml`` as the
lower median of ``fy`` / ``cy`` over the panorama's source cameras (the JRDB toolkit takes a
``torch.median``, the lower of two middle values).

Single cameras (``images/image_k``, 752x480, not rectified): ``cameras.yaml`` gives K and the
plumb-bob D; the base -> camera extrinsics are the ``ego2cam`` matrices of ``lidars.yaml``
(metres), one set per lidar, which JRDB's toolkit (branch ProjectionFix) fitted by hand per
camera and lidar. ``cameras.yaml``'s own ``R``/``T`` (T in millimetres: the toolkit divides by
1000, and the cameras then sit ~5 cm from the rig axis) are not used: they relate the cameras
to the Occam rig, whose pose in the base frame JRDB does not publish, and its sensor numbering
does not match the image folders (its sensor_1 points where image_2 looks).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tracking.geometry.projection import CylindricalCamera, DistortedPinholeCamera
from tracking.geometry.transforms import FloatArray, RigidTransform, rot_z
from tracking.io.errors import DataFormatError, require_file

LIDARS = ("upper_velodyne", "lower_velodyne")
_DEFAULTS_KEYS = {"upper_velodyne": "lidar_upper_to_rgb", "lower_velodyne": "lidar_lower_to_rgb"}
# The five cameras JRDB ships single images of (image_0, 2, 4, 6, 8); the toolkit's median over
# them reproduces the published stitched projection (fy 482.924, cy 209.383).
STITCHED_SOURCE_SENSORS = ("sensor_0", "sensor_2", "sensor_4", "sensor_6", "sensor_8")
# JRDB's stitched panorama (width, height) in pixels, for calibrations without defaults.yaml.
JRDB_PANORAMA_SIZE = (3760, 480)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JRDBCameraIntrinsics:
    """One single camera of ``cameras.yaml``: K (3, 3), D (5,) plumb-bob distortion, size in px."""

    K: FloatArray
    D: FloatArray
    width: int
    height: int


@dataclass(frozen=True)
class JRDBCalibration:
    """lidars: {"upper_velodyne" | "lower_velodyne": lidar frame -> base frame};
    stitched: the panorama camera taking base-frame points; cameras: {"sensor_k": intrinsics}."""

    lidars: dict[str, RigidTransform]
    stitched: CylindricalCamera
    cameras: dict[str, JRDBCameraIntrinsics]
    source: str = ""
    # {"upper_velodyne" | "lower_velodyne": {"sensor_k": base frame -> camera k frame}}
    camera_extrinsics: dict[str, dict[str, RigidTransform]] = field(default_factory=dict)

    @classmethod
    def from_dir(
        cls, calib_dir: str | Path, *, stitched_sensors: Sequence[str] = STITCHED_SOURCE_SENSORS
    ) -> JRDBCalibration:
        """Same as ``read_jrdb_calibration``."""
        return read_jrdb_calibration(calib_dir, stitched_sensors=stitched_sensors)

    def lidar_to_base(self, lidar: str) -> RigidTransform:
        """Lidar frame -> base frame; ``lidar`` is "upper"/"lower" or "upper_velodyne"/"lower_velodyne"."""
        return self.lidars[lidar_name(lidar)]

    def stitched_camera(self) -> CylindricalCamera:
        """The stitched panorama as a cylinder, taking base-frame points."""
        return self.stitched

    def camera(
        self, index: int | str, lidar: str = "upper", *, distortion: str = "plumb_bob"
    ) -> DistortedPinholeCamera:
        """Single camera ``index`` (0, 2, 4, 6, 8 in JRDB; or "sensor_k") as a distorted pinhole
        camera taking base-frame points and giving raw ``image_k`` pixels.

        lidar: whose ``ego2cam`` fit to use; JRDB fitted one per lidar and they differ by up to
        ~6 cm / 0.7 deg, so project each lidar's points with its own when that matters.
        distortion: "plumb_bob" reads D as OpenCV/ROS ``(k1, k2, p1, p2, k3)``; "jrdb_toolkit"
        reproduces the toolkit's projection_test.py, which takes ``D[2]`` as the r^6 coefficient
        and drops the rest (on the sample frame neither matches the panorama clearly better).
        """
        sensor = index if isinstance(index, str) else f"sensor_{int(index)}"
        full = lidar_name(lidar)
        if sensor not in self.cameras:
            raise KeyError(f"{self.source}: no camera {sensor!r} (have {sorted(self.cameras)})")
        fits = self.camera_extrinsics.get(full, {})
        if sensor not in fits:
            raise KeyError(
                f"{self.source}: no {full.split('_')[0]}.{sensor}.ego2cam in lidars.yaml "
                f"(base -> camera known for {sorted(fits)})"
            )
        c = self.cameras[sensor]
        if distortion == "plumb_bob":
            D = c.D
        elif distortion == "jrdb_toolkit":
            D = np.array([c.D[0], c.D[1], 0.0, 0.0, c.D[2]])
        else:
            raise ValueError(
                f"distortion must be 'plumb_bob' or 'jrdb_toolkit', got {distortion!r}"
            )
        return DistortedPinholeCamera(c.K, D, c.width, c.height, fits[sensor])


def lidar_name(lidar: str) -> str:
    """ "upper" / "upper_velodyne" -> "upper_velodyne" (likewise lower); ValueError otherwise."""
    full = lidar if lidar.endswith("_velodyne") else f"{lidar}_velodyne"
    if full not in LIDARS:
        raise ValueError(f"lidar must be one of {LIDARS} (or upper/lower), got {lidar!r}")
    return full


def _load_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise DataFormatError(path, f"not valid YAML ({exc})".replace("\n", " ")) from None


def _get(tree: Any, path: Path, keys: Sequence[str]) -> Any:
    node = tree
    for i, key in enumerate(keys):
        if not isinstance(node, dict) or key not in node:
            raise DataFormatError(path, "missing calibration key", field=".".join(keys[: i + 1]))
        node = node[key]
    return node


def _numbers(value: Any, path: Path, field: str, count: int) -> FloatArray:
    """A list or a whitespace string of ``count`` finite numbers."""
    try:
        if isinstance(value, str):
            arr = np.array([float(t) for t in value.split()], dtype=np.float64)
        else:
            arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise DataFormatError(
            path, f"expected {count} numbers, got {value!r}", field=field
        ) from None
    if arr.size != count:
        raise DataFormatError(path, f"expected {count} numbers, got {arr.size}", field=field)
    if not np.isfinite(arr).all():
        raise DataFormatError(path, f"non-finite value in {arr.tolist()}", field=field)
    return arr


def lidar_to_base_from_defaults(defaults: Any, path: Path) -> dict[str, RigidTransform]:
    """The two lidar -> base transforms of a parsed ``defaults.yaml``."""
    out = {}
    for lidar, key in _DEFAULTS_KEYS.items():
        base = ("calibrated", key)
        t = _numbers(
            _get(defaults, path, (*base, "translation")), path, ".".join((*base, "translation")), 3
        )
        r = _numbers(
            _get(defaults, path, (*base, "rotation")), path, ".".join((*base, "rotation")), 3
        )
        if abs(r[0]) > 1e-12 or abs(r[1]) > 1e-12:
            raise DataFormatError(
                path,
                f"only a rotation about z is supported, got {r.tolist()}",
                field=".".join((*base, "rotation")),
            )
        rz = rot_z(float(r[2]))
        out[lidar] = RigidTransform(rz, -rz @ t)
    return out


def _rigid(value: Any, path: Path, field: str) -> RigidTransform:
    """A 4x4 rigid matrix (bottom row 0 0 0 1, rotation orthonormal to 1e-5)."""
    m = _numbers(value, path, field, 16).reshape(4, 4)
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0]) or not np.allclose(
        m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-5
    ):
        raise DataFormatError(path, f"not a rigid 4x4 transform: {m.tolist()}", field=field)
    return RigidTransform.from_matrix(m)


def camera_extrinsics_from_lidars_yaml(
    lidars: Any, path: Path
) -> dict[str, dict[str, RigidTransform]]:
    """{lidar: {"sensor_k": base -> camera}} from the ``<lidar>.sensor_k.ego2cam`` matrices of a
    parsed ``lidars.yaml`` (empty where a lidar lists none)."""
    out: dict[str, dict[str, RigidTransform]] = {}
    for lidar in LIDARS:
        name = lidar.split("_")[0]
        node = lidars.get(name) if isinstance(lidars, dict) else None
        fits = {}
        for key in node or {}:
            if str(key).startswith("sensor_"):
                ego2cam = _get(lidars, path, (name, str(key), "ego2cam"))
                fits[str(key)] = _rigid(ego2cam, path, f"{name}.{key}.ego2cam")
        out[lidar] = fits
    return out


def lidar_to_base_from_lidars_yaml(lidars: Any, path: Path) -> dict[str, RigidTransform]:
    """The ``lidar2ego`` matrices of a parsed JRDB 2022 ``lidars.yaml``."""
    out = {}
    for lidar in LIDARS:
        name = lidar.split("_")[0]
        m = _numbers(
            _get(lidars, path, (name, "lidar2ego")), path, f"{name}.lidar2ego", 16
        ).reshape(4, 4)
        out[lidar] = RigidTransform.from_matrix(m)
    return out


def _lower_median(values: Sequence[float]) -> float:
    s = np.sort(np.asarray(values, dtype=np.float64))
    return float(s[(len(s) - 1) // 2])


def read_jrdb_calibration(
    calib_dir: str | Path, *, stitched_sensors: Sequence[str] = STITCHED_SOURCE_SENSORS
) -> JRDBCalibration:
    """Read ``cameras.yaml`` and ``defaults.yaml`` under ``calib_dir`` (without defaults.yaml,
    the lidar transforms come from ``lidars.yaml`` and the panorama size is JRDB's 3760x480).

    stitched_sensors: the cameras whose median ``fy``/``cy`` give the panorama's vertical model.
    """
    root = Path(calib_dir)
    cameras_path = require_file(root / "cameras.yaml", "JRDB calibration cameras.yaml")
    defaults_path, lidars_path = root / "defaults.yaml", root / "lidars.yaml"
    lidars_tree = _load_yaml(lidars_path) if lidars_path.is_file() else None
    extrinsics = (
        camera_extrinsics_from_lidars_yaml(lidars_tree, lidars_path)
        if lidars_tree is not None
        else {}
    )
    if defaults_path.is_file():
        defaults = _load_yaml(defaults_path)
        lidars = lidar_to_base_from_defaults(defaults, defaults_path)
        size = [
            int(
                _numbers(
                    _get(defaults, defaults_path, ("image", k)), defaults_path, f"image.{k}", 1
                )[0]
            )
            for k in ("width", "height")
        ]
        width, height = size
        offset = (defaults.get("image") or {}).get("stitched_image_offset", width / 2)
        if float(offset) != width / 2:
            raise DataFormatError(
                defaults_path,
                f"the cylinder model puts straight ahead at column width/2 = {width / 2}, got {offset}",
                field="image.stitched_image_offset",
            )
    elif lidars_path.is_file():
        lidars = lidar_to_base_from_lidars_yaml(lidars_tree, lidars_path)
        width, height = JRDB_PANORAMA_SIZE
        log.info("%s: no defaults.yaml, panorama size taken as %dx%d", root, width, height)
    else:
        raise FileNotFoundError(
            f"JRDB calibration: neither defaults.yaml nor lidars.yaml in {root}"
        )
    cams = _get(_load_yaml(cameras_path), cameras_path, ("cameras",))
    cameras = {}
    for name in cams:
        field = f"cameras.{name}"
        K = _numbers(_get(cams, cameras_path, (name, "K")), cameras_path, f"{field}.K", 9).reshape(
            3, 3
        )
        D = _numbers(_get(cams, cameras_path, (name, "D")), cameras_path, f"{field}.D", 5)
        w = int(
            _numbers(_get(cams, cameras_path, (name, "width")), cameras_path, f"{field}.width", 1)[
                0
            ]
        )
        h = int(
            _numbers(
                _get(cams, cameras_path, (name, "height")), cameras_path, f"{field}.height", 1
            )[0]
        )
        cameras[str(name)] = JRDBCameraIntrinsics(K, D, w, h)
    missing = [s for s in stitched_sensors if s not in cameras]
    if missing:
        raise DataFormatError(
            cameras_path,
            "camera needed for the stitched model is absent",
            field=f"cameras.{missing[0]}",
        )
    stitched = CylindricalCamera(
        width=width,
        height=height,
        focal_v=_lower_median([cameras[s].K[1, 1] for s in stitched_sensors]),
        v0=_lower_median([cameras[s].K[1, 2] for s in stitched_sensors]),
    )
    return JRDBCalibration(lidars, stitched, cameras, str(root), extrinsics)


def write_jrdb_calibration(calib_dir: str | Path, calib: JRDBCalibration) -> None:
    """Write ``defaults.yaml``, ``lidars.yaml`` (``lidar2ego`` and each camera's ``ego2cam``) and
    ``cameras.yaml``, which ``read_jrdb_calibration`` reads back.

    Lidar transforms must be rotations about z (JRDB's own convention); single cameras are
    written as given (a generator should make ``stitched`` their lower median fy/cy).
    """
    root = Path(calib_dir)
    root.mkdir(parents=True, exist_ok=True)
    calibrated = {}
    for lidar, key in _DEFAULTS_KEYS.items():
        tf = calib.lidars[lidar]
        theta = float(np.arctan2(tf.rotation[1, 0], tf.rotation[0, 0]))
        if not np.allclose(tf.rotation, rot_z(theta), atol=1e-9):
            raise ValueError(
                f"{lidar}: JRDB stores only rotations about z, got {tf.rotation.tolist()}"
            )
        t = -(tf.rotation.T @ tf.translation)
        calibrated[key] = {"translation": [float(v) for v in t], "rotation": [0.0, 0.0, theta]}
    cam = calib.stitched
    defaults = {
        "calibrated": calibrated,
        "image": {
            "width": cam.width,
            "height": cam.height,
            "stitched_image_offset": cam.width // 2,
        },
        "frames": {"global": "base_link", "rgb360": "occam"},
    }
    cameras = {
        name: {
            "width": c.width,
            "height": c.height,
            "D": " ".join(repr(float(v)) for v in c.D),
            "K": " ".join(repr(float(v)) for v in c.K.ravel()),
        }
        for name, c in calib.cameras.items()
    }
    (root / "defaults.yaml").write_text(yaml.safe_dump(defaults, sort_keys=False), encoding="utf-8")
    lidars_yaml = {
        lidar.split("_")[0]: {
            "lidar2ego": calib.lidars[lidar].matrix().tolist(),
            **{
                sensor: {"ego2cam": tf.matrix().tolist()}
                for sensor, tf in calib.camera_extrinsics.get(lidar, {}).items()
            },
        }
        for lidar in LIDARS
    }
    (root / "lidars.yaml").write_text(
        yaml.safe_dump(lidars_yaml, sort_keys=False), encoding="utf-8"
    )
    (root / "cameras.yaml").write_text(
        yaml.safe_dump({"cameras": cameras}, sort_keys=False), encoding="utf-8"
    )
