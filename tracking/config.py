"""Tracker configuration: every switch of the tracking block, documented where it is defined.

Presets with the paper's parameter sets live in ``tracking/presets/*.yaml`` (``load_preset``).
Each behaviour that deliberately differs from the paper is an option whose comment says why.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

PRESET_DIR = Path(__file__).resolve().parent / "presets"


class ConfigError(ValueError):
    """An unknown key or a bad value in a tracker config (names the key)."""


@dataclass
class KalmanConfig:
    """Constant-velocity Kalman filter over (x, y, z, l, w, h, yaw, vx, vy), ground frame, SI units."""

    # seconds between frames when the frames carry no timestamp (``FrameInput.timestamp`` None):
    # the tracker then predicts over ``frame_period_s * (frame index difference)``; with
    # timestamps it predicts over the real time between frames. KITTI 10 Hz; JRDB 15 fps
    frame_period_s: float = 0.1
    # standard deviations of the initial state (a new track: box from the detection, velocity 0)
    init_std: list[float] = field(
        default_factory=lambda: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.3, 10.0, 10.0]
    )
    # process noise standard deviations per frame period (velocity: m/s per frame)
    process_std: list[float] = field(
        default_factory=lambda: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 1.0, 1.0]
    )
    # 3D detection noise, (x, y, z, l, w, h, yaw)
    meas_std_3d: list[float] = field(default_factory=lambda: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2])
    meas_std_2d_px: float = 8.0  # 2D box corner noise, pixels
    # the 2D measurement is the projected 3D-box hull scaled about its centre by (width, height)
    # factors; paper: [1, 1] (the hull itself). A silhouette's box is narrower than the hull of
    # its 3D box's corners: an unscaled hull biases the dual update (it pushes tracks away in
    # range to shrink the hull). Calibrate with scripts/tune_jrdb.py --calibrate-hull.
    hull_scale_2d: list[float] = field(default_factory=lambda: [1.0, 1.0])
    # LiDAR detectors confuse front and back: a yaw innovation beyond pi/2 is taken as a flip
    heading_flip: bool = True


@dataclass
class AssociationConfig:
    """JPDA association (both rounds)."""

    gate_probability: float = 0.95  # chi2 quantile of the Mahalanobis gate (paper: 0.95)
    # 'entropy': per cluster the cost (appearance or 3D IoU) whose marginals have lower entropy
    # (paper); 'iou' or 'appearance': one fixed cost everywhere (ablation); 'sum': both costs
    # added per pair, one joint likelihood of overlap and feature distance (not in the paper;
    # round 1 only, with the fused feature's fit, tracking/appearance_llr.py; round 2 keeps
    # 'entropy')
    cost: str = "entropy"
    use_appearance: bool = True  # False: 3D IoU only (ablation; also automatic without features)
    detection_prob: float = 0.9  # P_D of the missed-detection term
    clutter_density: float = 0.1  # lambda of the clutter term, per unit cost
    iou_temperature: float = 0.25  # cost (1 - IoU) / T is a negative log-likelihood
    appearance_temperature: float = 0.5  # squared L2 feature distance / T
    # subtracted from the squared feature distance before / T (cost 'sum' only): the distance
    # at which appearance is neutral, so a near feature lowers a pair's cost and a far one raises it
    appearance_offset: float = 0.0
    # where appearance_temperature and appearance_offset come from: 'preset' (the numbers above)
    # or 'bundle' (the fit the fusion training measured on its val split for the feature in use,
    # stored in the bundle's manifest; models/fusion/calibration.py). The Tracker itself only
    # reads the two numbers: 'bundle' is resolved by whatever builds it from a bundle
    # (jrmot-track, Pipeline.from_bundle), which refuses when the bundle has no fit
    appearance_calibration: str = "preset"
    # not in the paper: adds 0.5 * w * Mahalanobis^2 to the pair cost, so overlapping clusters
    # still prefer kinematically closer detections (0 = paper); the 3D round and Tracker2D (the
    # 3D tracker's 2D-only round ignores it)
    mahalanobis_weight: float = 0.0
    method: str = (
        "auto"  # 'auto': exact enumeration for small clusters, m-best above; 'exact'; 'mbest'
    )
    exact_max_tracks: int = 6  # clusters with more tracks use m-best (auto)
    exact_max_events: int = 20000  # or with more joint events than this (bound on the product)
    m_best: int = 20  # number of best joint events (Murty) for large clusters
    # bound on the worst frame (not in the paper): a cluster of more tracks than this uses only
    # its ``huge_cluster_m_best`` best joint events. Murty's cost grows as m_best x tracks
    # assignment problems (a 198-track cluster with m_best 20 took 25 s a frame); one event is a
    # single assignment problem. 40: twice the largest cluster of a tracked crowd (the 200
    # walkers of scripts/bench_gaps.py: 20 tracks), so only a degenerate frame (a gap just
    # inside ``lifecycle.max_gap_s``, a pile-up of detections) is affected
    huge_cluster_tracks: int = 40
    # 1: the single best joint event (hard 0/1 marginals, global nearest neighbour); more costs
    # about (huge_cluster_m_best - 1) x tracks assignment problems
    huge_cluster_m_best: int = 1
    p_assn: float = 0.65  # minimum JPDA probability of a Hungarian match (appearance refresh)
    appearance_momentum: float = 0.0  # 0 = replace the track feature by the matched one (paper)
    update_2d: bool = True  # dual update: PDA EKF with the 2D box after the 3D update (paper)
    # detector 2D boxes are clipped to the image, the projected hull is not: skip the 2D update of
    # tracks whose hull leaves the image (not in the paper)
    skip_2d_update_if_truncated: bool = True
    second_round_2d: bool = True  # associate unmatched tracks to 2D-only detections (paper)
    iou2d_temperature: float = 0.25
    count_2d_only_as_hit: bool = True  # a 2D-only match keeps a track alive (paper)


@dataclass
class LifecycleConfig:
    """tentative -> confirmed after n_init matches; deleted after n_term consecutive misses."""

    n_init: int = 2
    n_term: int = 2
    # a tentative track is deleted after this many misses (deep_sort / JRMOT code: 1)
    tentative_n_term: int = 1
    birth_min_score: float = float("-inf")  # detections below this score never start a track
    # None: a frame is a hit when the Hungarian match on the marginals reaches p_assn (paper);
    # a number: also when the track's detection probability 1 - beta0 reaches it (not in the
    # paper: two detections splitting one track's probability no longer count as a miss)
    hit_min_prob: float | None = None
    min_det_score: float = float("-inf")  # 3D detections below this are dropped on input
    # 2D-only detections (FrameInput.dets2d) below this are dropped on input, in the 2D
    # detector's own units (ScoresConfig calibrates 3D scores only). min_det_score does not apply
    # to them: a saved file's 2D-only rows scoring 0.1-0.3 fed the 2D-only round (at its default
    # iou2d_temperature) and cost 13 MOTA on the benchmark's val split. Thin boxes
    # (min_box_points) are 3D detections that passed min_det_score; this rule does not see them
    min_det_score_2d: float = float("-inf")
    # a 3D detection whose box holds fewer LiDAR points than this (``Detections3D.points``, which
    # the detection block counts) has no usable 3D box: it becomes a 2D-only detection (its 2D box
    # and 2D feature join the 2D-only round, which updates tracks and starts none) or, without a
    # 2D box, is dropped; both counted in ``TrackerStats``. 0: off; rows without a count are kept.
    # Why: on the benchmark's generated set, F-PointNet boxes (score >= 0.3) holding < 20 points
    # overlap a person's label (3D IoU >= 0.5) 3% (val) / 4% (test) of the time, those with >= 40
    # points 85%
    min_box_points: int = 0
    # a gap of more than this many seconds between two frames (timestamps, or frame index
    # difference x frame_period_s without them) ends every track: the constant-velocity
    # prediction over a long dropout is meaningless and its covariance opens gates over the whole
    # scene (one cluster swallows every track; an old id lands on a new person far away). The
    # next frame starts new tracks with new ids. None: never (the paper's behaviour). 1 s: a
    # walker at 1.4 m/s moves 1.4 m, about the spacing of a crowd, and it is longer than any
    # preset's n_term of frames (JRDB 5 at 15 fps = 0.33 s, KITTI up to 8 at 10 Hz = 0.8 s), so
    # a sequence without gaps never reaches it
    max_gap_s: float | None = 1.0
    # re-identification of ended tracks (tracking/lost_tracks.py; not in the paper). None: off.
    # A number: a confirmed track that ends is kept this many seconds; a newly confirmed track
    # takes its id when their features' log-likelihood ratio (the 'sum' cost's fit) is at least
    # reid_min_llr nats and it is within reid_radius_m + reid_max_speed_mps x the time since the
    # ended track's last match. Needs association.cost 'sum' (the fit that makes the LLR)
    reid_window_s: float | None = None
    reid_min_llr: float = 3.0
    reid_radius_m: float = 1.0
    reid_max_speed_mps: float = 2.0
    # confirmed tracks whose ground centres are closer than this (m) follow one person (JPDA
    # lets two tracks share its detections): all but the lowest id are deleted
    # (tracking/coincident.py; not in the paper). None: off
    merge_within_m: float | None = None


@dataclass
class OutputConfig:
    """Which tracks a frame reports (trackeval counts every box it is given)."""

    confirmed_only: bool = True
    # report a track only while its consecutive misses are at most this: 0 = matched in this
    # frame; more also reports the predicted box through short detector gaps
    max_misses: int = 0
    # tracks with a mean detection score below this are not reported (AB3DMOT-style score rule)
    min_mean_score: float = float("-inf")
    # 'projected': hull of the filtered 3D box; 'detection': the matched detection's 2D box where
    # it has one (better localised on KITTI's 2D metric), else the projected hull
    box2d: str = "projected"
    # 'filtered': the Kalman state's box; 'detection': the matched 3D detection's box where the
    # track has one this frame (the state lags a moving pedestrian's detections)
    box3d: str = "filtered"
    # not in the paper: report a track's yaw as the direction of its filtered ground velocity
    # (vx, vy) where that speed reaches this many m/s, else the state's yaw; None: the state's
    # yaw (paper). A walker faces where it walks, while a LiDAR detector's heading of a
    # near-round person is close to noise (the benchmark's F-PointNet: error std 0.85 rad, a
    # uniform angle's 0.91). Applied to the reported box only: the filter still tracks yaw
    yaw_from_motion_speed: float | None = None
    # offline, over whole tracks (applied by the batch runners after a sequence, like AB3DMOT's
    # submission filter; not in the paper). 'running': each box carries the track's mean detection
    # score so far (online); 'final': every box of a track carries its mean over the whole track,
    # so a score threshold (AB3DMOT's evaluator sweeps one) keeps or drops whole tracks
    track_score: str = "running"
    min_track_score: float = float("-inf")  # whole tracks with a final mean score below: dropped
    min_track_boxes: int = 0  # whole tracks with fewer reported boxes than this: dropped


@dataclass
class GroundConfig:
    """People stand on a flat ground of known height (``tracking/ground.py``; not in the paper).

    With ``z_m`` set, every 3D detection that carries ``Detections3D.top_z`` (the highest LiDAR
    point in its box's column, which the detection block measures) is rebuilt on input: height
    ``h = top_z + top_offset_m - z_m`` where that lies in [min_height_m, max_height_m] (else the
    detector's own height), and centre ``z = z_m + h / 2``, so the box stands on the ground.
    Detections without ``top_z`` (older files, boxes from elsewhere) are left as they are, and
    counted. Why: on the benchmark's generated set the F-PointNet height is close to noise (error
    std 0.13 m, the labels' own spread 0.14 m) and its bottom is off by 0.12 m std, while the
    highest point in the column misses the head's top by 0.10 m with a robust std of 0.06 m.
    Fit all four numbers on a split's labels: ``scripts/tune_jrdb.py --calibrate-boxes``.
    """

    z_m: float | None = None  # ground-frame z of the ground (JRDB: base frame, metres); None: off
    top_offset_m: float = 0.1  # head top above the highest point in the column (beam spacing)
    min_height_m: float = 1.0  # a column-top height outside [min, max]: not the person's head
    max_height_m: float = 2.2


@dataclass
class CentroidConfig:
    """3D boxes centred on their LiDAR points (``tracking/centroid.py``; not in the paper).

    With ``radial_offset_m`` set, every 3D detection that carries ``Detections3D.centroid`` (the
    mean [x, y] of the LiDAR points inside its box, which the detection block measures) moves its
    ground centre to ``weight * (centroid + radial_offset_m * ray) + (1 - weight) * centre``,
    ``ray`` the unit ground direction from the sensor (the frame's origin: JRDB's two LiDARs sit
    on the base frame's z axis) to the centroid. The points lie on the person's near surface, so
    their mean is short of the centre by about half the body's depth. Why: on the benchmark's val
    split the shifted centroid of an F-PointNet box's points is closer to the label's centre
    than F-PointNet's own (radial error std 0.042 vs 0.059 m, lateral 0.038 vs 0.051 m).
    Detections without ``centroid`` are left as they are, and counted. Fit the offset on a
    split's labels: ``scripts/tune_jrdb.py --calibrate-boxes`` (it reports both rules).
    """

    radial_offset_m: float | None = None  # None: off
    weight: float = 1.0  # in (0, 1]: 1 puts the box on the shifted centroid


@dataclass
class ScoresConfig:
    """Detector score calibration (``tracking.scores``): which detector the preset's score rules
    were fitted for, and that detector's raw scores at the quantile levels 0, 1/K, ..., 1.

    With ``quantiles`` set, the runners map every 3D detection score to its rank in [0, 1] on
    input (``ScoreCalibration``), so ``lifecycle.birth_min_score``, ``lifecycle.min_det_score`` and
    ``output.min_mean_score`` are calibrated units (0.3 = "above 30% of this detector's boxes")
    and the reported track scores are means of calibrated scores. Empty: raw scores (the rules
    are in the detector's own units). Fit one with ``jrmot-track kitti --fit-scores`` (no labels).
    2D detector scores (RRC, already in [0, 1]) are not calibrated.
    """

    detector: str = ""  # the detector the quantiles describe ('pointrcnn', ...)
    quantiles: list[float] = field(default_factory=list)  # K + 1 raw scores, non-decreasing


@dataclass
class TrackerConfig:
    kalman: KalmanConfig = field(default_factory=KalmanConfig)
    association: AssociationConfig = field(default_factory=AssociationConfig)
    lifecycle: LifecycleConfig = field(default_factory=LifecycleConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    scores: ScoresConfig = field(default_factory=ScoresConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    centroid: CentroidConfig = field(default_factory=CentroidConfig)
    on_bad_detection: str = "skip"  # 'skip': drop the row, count and log it; 'raise'

    @staticmethod
    def from_dict(data: dict[str, Any], where: str = "config") -> TrackerConfig:
        return _build(TrackerConfig, data, where)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def override(self, dotted: dict[str, Any]) -> TrackerConfig:
        """A copy with ``{'association.p_assn': 0.6, ...}`` applied."""
        d = self.to_dict()
        for key, value in dotted.items():
            node = d
            parts = key.split(".")
            for p in parts[:-1]:
                if p not in node or not isinstance(node[p], dict):
                    raise ConfigError(f"override: unknown group '{p}' in '{key}'")
                node = node[p]
            if parts[-1] not in node:
                raise ConfigError(f"override: unknown key '{key}'")
            node[parts[-1]] = value
        return TrackerConfig.from_dict(d, "override")


_CHOICES = {
    "cost": ("entropy", "iou", "appearance", "sum"),
    "appearance_calibration": ("preset", "bundle"),
    "method": ("auto", "exact", "mbest"),
    "box2d": ("projected", "detection"),
    "box3d": ("filtered", "detection"),
    "track_score": ("running", "final"),
    "on_bad_detection": ("skip", "raise"),
}


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(fields)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)}; known: {sorted(fields)}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        f = fields[name]
        sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(sub):
            kwargs[name] = _build(type(sub), value, f"{where}.{name}")
            continue
        if name in _CHOICES and value not in _CHOICES[name]:
            raise ConfigError(f"{where}.{name}: {value!r} is not one of {_CHOICES[name]}")
        if isinstance(value, str) and value in ("-inf", "inf", ".inf", "-.inf"):
            value = float(value.replace(".", ""))
        kwargs[name] = value
    out = cls(**kwargs)
    _check_positive(out, where)
    if isinstance(out, KalmanConfig):
        for key, n in (
            ("init_std", 9), ("process_std", 9), ("meas_std_3d", 7), ("hull_scale_2d", 2),
        ):  # fmt: skip
            if len(getattr(out, key)) != n:
                raise ConfigError(f"{where}.{key}: expected {n} values")
    if isinstance(out, GroundConfig) and not out.min_height_m < out.max_height_m:
        raise ConfigError(
            f"{where}: min_height_m {out.min_height_m!r} must be below max_height_m "
            f"{out.max_height_m!r}"
        )
    if isinstance(out, CentroidConfig) and not out.weight <= 1.0:
        raise ConfigError(f"{where}.weight: {out.weight!r} must be in (0, 1]")
    return out


_POSITIVE = {
    KalmanConfig: ("frame_period_s",),
    AssociationConfig: ("huge_cluster_tracks", "huge_cluster_m_best", "appearance_temperature"),
    LifecycleConfig: (
        "max_gap_s",
        "reid_window_s",
        "reid_radius_m",
        "reid_max_speed_mps",
        "merge_within_m",
    ),
    OutputConfig: ("yaw_from_motion_speed",),
    GroundConfig: ("min_height_m", "max_height_m"),
    CentroidConfig: ("weight",),
}
_NONE_ALLOWED = (
    "max_gap_s",
    "yaw_from_motion_speed",
    "reid_window_s",
    "z_m",
    "radial_offset_m",
    "merge_within_m",
)
_FINITE = {
    AssociationConfig: ("appearance_offset",),
    LifecycleConfig: ("reid_min_llr",),
    GroundConfig: ("z_m", "top_offset_m"),
    CentroidConfig: ("radial_offset_m",),
}
# score thresholds: -inf (keep all) and inf are meaningful, NaN is not (every comparison with it
# is False, so a NaN rule would silently drop every detection or track)
_NOT_NAN = {
    LifecycleConfig: ("birth_min_score", "min_det_score", "min_det_score_2d"),
    OutputConfig: ("min_mean_score", "min_track_score"),
}


def _check_positive(out: Any, where: str) -> None:
    """ConfigError naming a key of ``_POSITIVE`` that is not a number > 0 (NaN included; None
    allowed for the keys of ``_NONE_ALLOWED``, whose type is ``float | None``), of ``_FINITE``
    that is not finite, or of ``_NOT_NAN`` that is NaN."""
    for key in _POSITIVE.get(type(out), ()):
        v = getattr(out, key)
        if v is None and key in _NONE_ALLOWED:
            continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
            raise ConfigError(f"{where}.{key}: {v!r} must be a number > 0")
    for key in _FINITE.get(type(out), ()):
        v = getattr(out, key)
        if v is None and key in _NONE_ALLOWED:
            continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{where}.{key}: {v!r} must be a finite number")
    for key in _NOT_NAN.get(type(out), ()):
        v = getattr(out, key)
        if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v):
            raise ConfigError(f"{where}.{key}: {v!r} must be a number (inf and -inf allowed)")


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """Command-line ``--set KEY=VALUE`` items -> ``{KEY: VALUE parsed as YAML}`` for
    ``TrackerConfig.override`` (``association.p_assn=0.6``, ``kalman.hull_scale_2d=[1.1, 1.0]``).
    ``ConfigError`` names the item without ``=`` or whose value is not YAML."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as err:
            raise ConfigError(f"--set {item!r}: the value is not YAML ({err})") from err
    return out


def load_preset(name_or_path: str | os.PathLike[str]) -> TrackerConfig:
    """A preset by name ('kitti', 'kitti_car', 'jrdb', ...) or a YAML path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESET_DIR / f"{name_or_path}.yaml"
    if not path.exists():
        known = sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))
        raise ConfigError(f"tracker preset {name_or_path!r} not found; known: {known}")
    with open(path) as fh:
        data = yaml.safe_load(fh) or {}
    return TrackerConfig.from_dict(data, str(path))


def non_default(cfg: TrackerConfig, keys: Iterable[str]) -> dict[str, Any]:
    """``{dotted key: value}`` of those ``keys`` ('association.update_2d', ...) whose value in
    ``cfg`` differs from ``TrackerConfig()``'s."""
    given, default = cfg.to_dict(), TrackerConfig().to_dict()
    out = {}
    for key in keys:
        a, b = given, default
        for part in key.split("."):
            if not isinstance(a, dict) or part not in a:
                raise ConfigError(f"non_default: unknown key '{key}'")
            a, b = a[part], b[part]
        if a != b:
            out[key] = a
    return out


def reject_unhonoured(cfg: TrackerConfig, keys: Iterable[str], who: str) -> None:
    """ConfigError naming every key of ``keys`` that ``cfg`` sets away from its default: ``who``
    ignores those keys, and silently ignoring a setting gives results the user did not ask for."""
    bad = non_default(cfg, keys)
    if bad:
        listed = ", ".join(f"{k}={v!r}" for k, v in bad.items())
        raise ConfigError(
            f"{who} cannot honour {listed}: it ignores these keys; leave them at their defaults "
            "(or use the 3D tracker, tracking.tracker.Tracker)"
        )
