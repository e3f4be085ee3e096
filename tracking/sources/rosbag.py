"""ROS1 / ROS2 bags as frame sources (and a writer), through the pure-Python ``rosbags`` package.

No ROS install is needed. A frame is clocked by the panorama topic (``sensor_msgs/Image`` or
``sensor_msgs/CompressedImage``); each LiDAR topic (``sensor_msgs/PointCloud2``, in that LiDAR's
own frame) contributes the scan nearest in time within ``sync_tolerance_s``. Times are the
messages' header stamps. Calibration (panorama model, LiDAR -> base transforms) is not in a bag:
the caller passes it (e.g. from a JRDB ``calibration/`` folder).
"""

from __future__ import annotations

import bisect
import logging
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray, RigidTransform
from tracking.sources.frame import LIDARS, SensorFrame, SkipCounter, SourceError
from tracking.sources.images import decode_image, encode_jpeg

log = logging.getLogger(__name__)

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CLOUD_TYPE = "sensor_msgs/msg/PointCloud2"
DEFAULT_IMAGE_TOPIC = "/ros_indigo/stitched_image0/compressed"
DEFAULT_CLOUD_TOPICS = {
    "upper": "/upper_velodyne/velodyne_points",
    "lower": "/lower_velodyne/velodyne_points",
}

# sensor_msgs/PointField datatypes -> numpy
_POINTFIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def _typestore(ros1: bool):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)


def _stamp_seconds(header) -> float:
    s = header.stamp
    return float(s.sec) + float(s.nanosec) * 1e-9


# ----------------------------------------------------------------------------------- decoding


def pointcloud2_to_xyzi(msg, where: str) -> FloatArray:
    """A ``sensor_msgs/PointCloud2`` -> (N, 4) float64 [x, y, z, intensity] in its header frame.

    Points with a non-finite coordinate (no return) are dropped; intensity is 0 when absent.
    """
    fields = {f.name: f for f in msg.fields}
    missing = [k for k in "xyz" if k not in fields]
    if missing:
        raise SourceError(
            f"{where}: field 'fields': PointCloud2 lacks {missing}, has {sorted(fields)}"
        )
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    channels = [k for k in ("x", "y", "z", "intensity") if k in fields]
    for k in channels:
        f = fields[k]
        if f.datatype not in _POINTFIELD_DTYPES:
            raise SourceError(f"{where}: field '{k}': unknown PointField datatype {f.datatype}")
        names.append(k)
        formats.append(order + _POINTFIELD_DTYPES[f.datatype])
        offsets.append(f.offset)
    n = int(msg.width) * int(msg.height)
    step = int(msg.point_step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if n and (step <= 0 or int(msg.row_step) * int(msg.height) > data.size or n * step > data.size):
        raise SourceError(
            f"{where}: field 'data': {data.size} bytes for {n} points of {step} bytes (truncated?)"
        )
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    rows = []
    for r in range(int(msg.height)):
        row = data[r * int(msg.row_step) : r * int(msg.row_step) + int(msg.width) * step]
        rows.append(np.frombuffer(row.tobytes(), dtype=dtype))
    rec = np.concatenate(rows) if rows else np.zeros(0, dtype=dtype)
    inten = rec["intensity"] if "intensity" in channels else np.zeros(len(rec))
    pts = np.stack([rec["x"], rec["y"], rec["z"], inten], axis=1).astype(np.float64)
    return pts[np.isfinite(pts[:, :3]).all(axis=1)]


def image_msg_to_rgb(msg, msgtype: str, where: str) -> NDArray[np.uint8]:
    """``sensor_msgs/Image`` (rgb8/bgr8/mono8) or ``CompressedImage`` -> (H, W, 3) uint8 RGB."""
    if msgtype.endswith("CompressedImage"):
        return decode_image(np.asarray(msg.data, dtype=np.uint8), where)
    enc = str(msg.encoding).lower()
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    channels = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(enc)
    if channels is None:
        raise SourceError(
            f"{where}: field 'encoding': unsupported '{msg.encoding}' (rgb8, bgr8, mono8)"
        )
    if data.size < h * step or step < w * channels:
        raise SourceError(
            f"{where}: field 'data': {data.size} bytes for {h}x{w} {enc} (truncated?)"
        )
    img = data[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if enc == "bgr8":
        img = img[:, :, ::-1]
    elif enc == "mono8":
        img = np.repeat(img, 3, axis=2)
    return np.ascontiguousarray(img)


# ----------------------------------------------------------------------------------- reading


@dataclass
class _Msg:
    topic: str
    stamp: float
    msgtype: str
    raw: bytes


class RosbagSource:
    """Frames from a ROS1 ``.bag`` file or a ROS2 bag folder.

    image_topic: the stitched panorama topic. cloud_topics: {lidar name ("upper"/"lower") -> topic}.
    camera / lidar_to_base: calibration (points leave the source in the base frame through it).
    on_bad_frame: "skip" (counted, logged; the default for recordings) or "raise".
    """

    def __init__(
        self,
        path: str | Path,
        *,
        camera: CylindricalCamera,
        lidar_to_base: Mapping[str, RigidTransform],
        image_topic: str = DEFAULT_IMAGE_TOPIC,
        cloud_topics: Mapping[str, str] | None = None,
        sync_tolerance_s: float = 0.05,
        on_bad_frame: Literal["skip", "raise"] = "skip",
        name: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.name = name or self.path.stem
        self.camera = camera
        self.lidar_to_base = dict(lidar_to_base)
        self.image_topic = image_topic
        self.cloud_topics = dict(DEFAULT_CLOUD_TOPICS if cloud_topics is None else cloud_topics)
        unknown = [k for k in self.cloud_topics if k not in LIDARS or k not in self.lidar_to_base]
        if unknown:
            raise SourceError(
                f"{self.path}: cloud topic names {unknown} must be LiDARs with a calibration {LIDARS}"
            )
        self.sync_tolerance_s = sync_tolerance_s
        self.on_bad_frame = on_bad_frame
        self.skips = SkipCounter()
        if not self.path.exists():
            raise SourceError(f"{self.path}: bag not found")

    def _open(self):
        from rosbags.highlevel import AnyReader

        try:
            reader = AnyReader(
                [self.path], default_typestore=_typestore(self.path.suffix == ".bag")
            )
            reader.open()
        except Exception as err:  # rosbags raises its own error types for unreadable bags
            raise SourceError(f"{self.path}: not a readable ROS1/ROS2 bag ({err})") from err
        return reader

    def _check_topics(self, reader) -> None:
        have = {c.topic: c.msgtype for c in reader.connections}
        wanted = [(self.image_topic, IMAGE_TYPES)] + [
            (t, (CLOUD_TYPE,)) for t in self.cloud_topics.values()
        ]
        for topic, types in wanted:
            if topic not in have:
                listing = ", ".join(f"{t} [{m}]" for t, m in sorted(have.items()))
                raise SourceError(
                    f"{self.path}: field 'topic': '{topic}' not in the bag; it has: {listing}"
                )
            if have[topic] not in types:
                raise SourceError(
                    f"{self.path}: field 'topic': '{topic}' is {have[topic]}, expected {' or '.join(types)}"
                )

    def _messages(self, reader) -> Iterator[_Msg]:
        topics = {self.image_topic, *self.cloud_topics.values()}
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            yield _Msg(conn.topic, _stamp_seconds(msg.header), conn.msgtype, msg)

    def __iter__(self) -> Iterator[SensorFrame]:
        reader = self._open()
        try:
            self._check_topics(reader)
            msgs = list(self._messages(reader))
        finally:
            reader.close()
        images = sorted((m for m in msgs if m.topic == self.image_topic), key=lambda m: m.stamp)
        by_lidar = {
            lidar: sorted((m for m in msgs if m.topic == topic), key=lambda m: m.stamp)
            for lidar, topic in self.cloud_topics.items()
        }
        stamps = {k: [m.stamp for m in v] for k, v in by_lidar.items()}
        for index, im in enumerate(images):
            where = f"{self.path}: message {index} on {self.image_topic} (t={im.stamp:.6f})"
            try:
                image = image_msg_to_rgb(im.raw, im.msgtype, where)
                clouds = {}
                for lidar, msgs_k in by_lidar.items():
                    j = _nearest(stamps[lidar], im.stamp)
                    if j is None or abs(stamps[lidar][j] - im.stamp) > self.sync_tolerance_s:
                        self.skips.skip(
                            "no_pointcloud",
                            f"{where}: no {lidar} scan within {self.sync_tolerance_s}s",
                        )
                        continue
                    clouds[lidar] = pointcloud2_to_xyzi(msgs_k[j].raw, f"{where}: {lidar} scan")
            except SourceError as err:
                if self.on_bad_frame == "raise":
                    raise
                self.skips.skip("bad_frame", str(err))
                continue
            yield SensorFrame(self.name, index, im.stamp, image, clouds)


def _nearest(sorted_stamps: list[float], t: float) -> int | None:
    if not sorted_stamps:
        return None
    i = bisect.bisect_left(sorted_stamps, t)
    cands = [j for j in (i - 1, i) if 0 <= j < len(sorted_stamps)]
    return min(cands, key=lambda j: abs(sorted_stamps[j] - t))


# ----------------------------------------------------------------------------------- writing


def _time(store, t: float):
    sec = int(np.floor(t))
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _header(store, t: float, frame_id: str, seq: int):
    cls = store.types["std_msgs/msg/Header"]
    if "seq" in cls.__dataclass_fields__:
        return cls(seq=seq, stamp=_time(store, t), frame_id=frame_id)
    return cls(stamp=_time(store, t), frame_id=frame_id)


def _cloud_msg(store, xyzi: FloatArray, t: float, frame_id: str, seq: int):
    pf = store.types["sensor_msgs/msg/PointField"]
    pts = np.ascontiguousarray(np.asarray(xyzi, dtype="<f4").reshape(-1, 4))
    names = ("x", "y", "z", "intensity")
    fields = [pf(name=k, offset=4 * i, datatype=7, count=1) for i, k in enumerate(names)]
    return store.types["sensor_msgs/msg/PointCloud2"](
        header=_header(store, t, frame_id, seq),
        height=1,
        width=len(pts),
        fields=fields,
        is_bigendian=False,
        point_step=16,
        row_step=16 * len(pts),
        data=pts.view(np.uint8).reshape(-1),
        is_dense=True,
    )


def _image_msg(store, frame: SensorFrame, compressed: bool, seq: int):
    header = _header(store, frame.timestamp, "occam", seq)
    if compressed:
        data = frame.image_bytes if frame.image_bytes is not None else encode_jpeg(frame.image)
        return store.types["sensor_msgs/msg/CompressedImage"](
            header=header, format="jpeg", data=np.frombuffer(data, dtype=np.uint8)
        )
    h, w = frame.image.shape[:2]
    return store.types["sensor_msgs/msg/Image"](
        header=header,
        height=h,
        width=w,
        encoding="rgb8",
        is_bigendian=0,
        step=3 * w,
        data=np.ascontiguousarray(frame.image).reshape(-1),
    )


def write_rosbag(
    path: str | Path,
    frames: Iterable[SensorFrame],
    *,
    ros_version: Literal[1, 2] = 1,
    image_topic: str = DEFAULT_IMAGE_TOPIC,
    cloud_topics: Mapping[str, str] | None = None,
    compressed: bool = True,
) -> int:
    """Record frames as a bag (ROS1 ``.bag`` file or ROS2 folder); returns the number of frames.

    Clouds are written in their LiDAR frames (``velodyne_<name>``), float32 x, y, z, intensity. With
    ``compressed`` the panorama is a ``CompressedImage`` holding the frame's ``image_bytes`` when it
    has them (so the bag decodes to exactly the source's pixels), else a fresh JPEG.
    """
    path = Path(path)
    cloud_topics = dict(DEFAULT_CLOUD_TOPICS if cloud_topics is None else cloud_topics)
    store = _typestore(ros_version == 1)
    img_type = IMAGE_TYPES[1] if compressed else IMAGE_TYPES[0]
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2

    writer: Writer1 | Writer2
    if ros_version == 1:
        writer = Writer1(path)
        serialize = store.serialize_ros1
    else:
        writer = Writer2(path, version=9)
        serialize = store.serialize_cdr
    count = 0
    with writer:
        img_conn = writer.add_connection(image_topic, img_type, typestore=store)
        cloud_conns = {
            k: writer.add_connection(t, CLOUD_TYPE, typestore=store)
            for k, t in cloud_topics.items()
        }
        for frame in frames:
            ns = int(round(frame.timestamp * 1e9))
            for lidar, conn in cloud_conns.items():
                if lidar in frame.clouds:
                    msg = _cloud_msg(
                        store, frame.clouds[lidar], frame.timestamp, f"velodyne_{lidar}", count
                    )
                    writer.write(conn, ns, serialize(msg, CLOUD_TYPE))
            msg = _image_msg(store, frame, compressed, count)
            writer.write(img_conn, ns, serialize(msg, img_type))
            count += 1
    return count
