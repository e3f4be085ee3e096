"""Crowd motion in the room: goal-directed walkers (social-force avoidance), standing groups,
lone standers, people entering and leaving by the doors, and the robot's own (optional) motion.

All positions are in the world frame of ``scene.py`` (metres, z-up, floor z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.scene import KIND_BOX, PersonLook, Scene, sample_look
from tracking.geometry.transforms import wrap_angle

WALK, STAND, GROUP = 0, 1, 2
BODY_RADIUS = 0.3  # metres, each person's personal-space radius in the force model
ROBOT_RADIUS = 0.6  # metres
TAU = 0.5  # s, relaxation time towards the desired velocity
PUSH_A, PUSH_B = 2.0, 0.3  # person-person repulsion strength (m/s^2) and range (m)
WALL_A, WALL_B = 3.0, 0.2  # obstacle / wall repulsion strength and range
WARMUP_S = 3.0  # simulated seconds before frame 0, so walkers are already moving


@dataclass
class FrameState:
    """People present in one frame. ids: (N,) int; xy: (N, 2) world; heading, leg_phase, speed: (N,)."""

    ids: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    leg_phase: np.ndarray
    speed: np.ndarray


@dataclass
class Crowd:
    """A simulated sequence: looks by person id, one FrameState per frame, robot poses.

    robot: (F, 3) [x, y, yaw] of the base frame in the world (its height is cfg.base_height).
    """

    looks: dict[int, PersonLook]
    frames: list[FrameState]
    robot: np.ndarray


@dataclass
class _Agents:
    ids: list[int] = field(default_factory=list)
    kind: list[int] = field(default_factory=list)
    xy: list[np.ndarray] = field(default_factory=list)
    vel: list[np.ndarray] = field(default_factory=list)
    heading: list[float] = field(default_factory=list)
    phase: list[float] = field(default_factory=list)
    v0: list[float] = field(default_factory=list)
    goal: list[np.ndarray] = field(default_factory=list)  # walkers: goal; standers: anchor
    exiting: list[bool] = field(default_factory=list)
    timer: list[float] = field(default_factory=list)  # s until the next goal / pause end

    def add(self, pid, kind, xy, heading, v0, goal, exiting=False, timer=0.0):
        self.ids.append(pid)
        self.kind.append(kind)
        self.xy.append(np.asarray(xy, dtype=np.float64))
        self.vel.append(np.zeros(2))
        self.heading.append(float(heading))
        self.phase.append(0.0)
        self.v0.append(float(v0))
        self.goal.append(np.asarray(goal, dtype=np.float64))
        self.exiting.append(exiting)
        self.timer.append(timer)

    def remove(self, keep: np.ndarray):
        for name in self.__dataclass_fields__:
            seq = getattr(self, name)
            setattr(self, name, [v for v, k in zip(seq, keep, strict=True) if k])


def _obstacle_vectors(scene: Scene, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, K) distances from each point to each static obstacle's surface and (N, K, 2) unit
    vectors pointing away from it (pillars, tables, crates)."""
    st = scene.static
    d = xy[:, None, :] - st.centre[None]
    c, s = np.cos(st.yaw), np.sin(st.yaw)
    along = c * d[..., 0] + s * d[..., 1]
    across = -s * d[..., 0] + c * d[..., 1]
    is_box = st.kind == KIND_BOX
    ca = np.where(is_box, np.clip(along, -st.half[:, 0], st.half[:, 0]), 0.0)
    cb = np.where(is_box, np.clip(across, -st.half[:, 1], st.half[:, 1]), 0.0)
    la, lb = along - ca, across - cb
    gap = np.hypot(la, lb)
    dist = np.where(is_box, gap, gap - st.half[:, 0])
    safe = np.maximum(gap, 1e-6)
    ux, uy = la / safe, lb / safe
    away = np.stack([c * ux - s * uy, s * ux + c * uy], axis=-1)
    return dist, away


def _free(scene: Scene, xy: np.ndarray, others: list[np.ndarray], clearance: float) -> bool:
    r = scene.room
    if abs(xy[0]) > r.half_x - clearance or abs(xy[1]) > r.half_y - clearance:
        return False
    if len(scene.static) and (_obstacle_vectors(scene, xy[None])[0] < clearance).any():
        return False
    return all(np.hypot(*(xy - o)) > 2 * BODY_RADIUS + 0.1 for o in others)


def _random_free_point(rng, scene, others, clearance=0.5, robot_xy=(0.0, 0.0)):
    r = scene.room
    for _ in range(100):
        xy = np.array([rng.uniform(-r.half_x, r.half_x), rng.uniform(-r.half_y, r.half_y)])
        if np.hypot(*(xy - robot_xy)) > ROBOT_RADIUS + 1.4 and _free(scene, xy, others, clearance):
            return xy
    return None


def _door_inside(scene: Scene, door: np.ndarray, depth: float) -> np.ndarray:
    """A point ``depth`` metres inside the room in front of a door."""
    r = scene.room
    x, y = door[0], door[1]
    if abs(abs(x) - r.half_x) < 1e-6:
        return np.array([x - np.sign(x) * depth, y])
    return np.array([x, y - np.sign(y) * depth])


def _new_walker_goal(rng, scene, agents, i, p_exit=0.3):
    exiting = len(scene.room.doors) > 0 and rng.random() < p_exit
    if exiting:
        door = scene.room.doors[rng.integers(len(scene.room.doors))]
        agents.goal[i] = _door_inside(scene, door, 0.25)
    else:
        g = _random_free_point(rng, scene, [], clearance=0.6)
        agents.goal[i] = g if g is not None else agents.xy[i].copy()
    agents.exiting[i] = exiting
    agents.timer[i] = 30.0


@dataclass
class _Spawner:
    """Adds people to the crowd: a fresh id, a sampled look and a start speed (walkers)."""

    rng: np.random.Generator
    cfg: SampleSetConfig
    agents: _Agents
    looks: dict[int, PersonLook] = field(default_factory=dict)
    next_id: int = 1

    def __call__(self, kind, xy, heading, goal, timer=0.0) -> int:
        """Index in ``agents`` of the new person."""
        self.looks[self.next_id] = sample_look(self.rng, self.cfg)
        v0 = self.rng.uniform(*self.cfg.walk_speed) if kind == WALK else 0.0
        self.agents.add(self.next_id, kind, xy, heading, v0, goal, timer=timer)
        self.next_id += 1
        return len(self.agents.ids) - 1


def simulate_crowd(rng: np.random.Generator, cfg: SampleSetConfig, scene: Scene) -> Crowd:
    """Simulate ``cfg.frames`` frames at ``cfg.fps`` (after a short warm-up)."""
    dt = 1.0 / cfg.fps
    agents = _Agents()
    spawn = _Spawner(rng, cfg, agents)
    _spawn_initial_crowd(rng, cfg, scene, agents, spawn)

    robot = np.zeros(3)
    robot[2] = rng.uniform(-np.pi, np.pi)
    robot_goal = robot[:2].copy()
    robot_poses = []
    frames: list[FrameState] = []
    n_warm = int(round(WARMUP_S * cfg.fps))
    for step in range(n_warm + cfg.frames):
        _spawn_at_doors(rng, cfg, scene, agents, spawn, dt)
        if cfg.ego_motion:
            robot_goal = _drive_robot(rng, cfg, scene, agents, robot, robot_goal, dt)
        _step(rng, cfg, scene, agents, robot[:2], dt)
        if step >= n_warm:
            frames.append(_frame_state(agents))
            robot_poses.append(robot.copy())
    return Crowd(looks=spawn.looks, frames=frames, robot=np.array(robot_poses).reshape(-1, 3))


def _spawn_initial_crowd(rng, cfg: SampleSetConfig, scene: Scene, agents: _Agents, spawn) -> None:
    """Walkers with a goal, standing conversation groups (in a ring, facing its centre) and lone
    standers, at free points of the room."""
    for _ in range(int(rng.integers(cfg.walkers[0], cfg.walkers[1] + 1))):
        xy = _random_free_point(rng, scene, agents.xy)
        if xy is not None:
            i = spawn(WALK, xy, rng.uniform(-np.pi, np.pi), xy)
            _new_walker_goal(rng, scene, agents, i, p_exit=0.2)
    for _ in range(int(rng.integers(cfg.groups[0], cfg.groups[1] + 1))):
        centre = _random_free_point(rng, scene, agents.xy, clearance=1.2)
        if centre is None:
            continue
        k = int(rng.integers(cfg.group_size[0], cfg.group_size[1] + 1))
        radius = 0.45 + 0.1 * k
        a0 = rng.uniform(0, 2 * np.pi)
        for j in range(k):
            a = a0 + 2 * np.pi * j / k + rng.normal(0, 0.2)
            xy = centre + radius * np.array([np.cos(a), np.sin(a)])
            if _free(scene, xy, agents.xy, 0.35):
                spawn(GROUP, xy, a + np.pi, xy)
    for _ in range(int(rng.integers(cfg.standing[0], cfg.standing[1] + 1))):
        xy = _random_free_point(rng, scene, agents.xy)
        if xy is not None:
            spawn(STAND, xy, rng.uniform(-np.pi, np.pi), xy)


def _spawn_at_doors(rng, cfg: SampleSetConfig, scene: Scene, agents: _Agents, spawn, dt) -> None:
    """People entering through the doors (Poisson, ``cfg.spawn_rate`` per second), walking in."""
    doors = scene.room.doors
    if len(doors) and rng.random() < cfg.spawn_rate * dt:
        door = doors[rng.integers(len(doors))]
        xy = _door_inside(scene, door, 0.45)
        if all(np.hypot(*(xy - o)) > 0.8 for o in agents.xy):
            into = np.arctan2(xy[1] - door[1], xy[0] - door[0])
            i = spawn(WALK, xy, into, xy)
            _new_walker_goal(rng, scene, agents, i, p_exit=0.0)


def _drive_robot(rng, cfg, scene: Scene, agents: _Agents, robot, robot_goal, dt) -> np.ndarray:
    """One step of the robot (``robot`` [x, y, yaw], moved in place) towards its goal: turn at a
    bounded rate, stop when someone is close. Returns the goal (a new one once reached)."""
    if np.hypot(*(robot_goal - robot[:2])) < 0.5:
        g = _random_free_point(rng, scene, agents.xy, clearance=1.5, robot_xy=robot[:2])
        robot_goal = g if g is not None else robot[:2].copy()
    to_goal = robot_goal - robot[:2]
    dist = np.hypot(*to_goal)
    if dist > 1e-6:
        want = np.arctan2(to_goal[1], to_goal[0])
        turn = float(wrap_angle(want - robot[2]))
        robot[2] += np.clip(turn, -0.6 * dt, 0.6 * dt)
        blocked = any(np.hypot(*(robot[:2] - o)) < ROBOT_RADIUS + 0.6 for o in agents.xy)
        v = 0.0 if blocked else cfg.ego_speed * max(0.0, np.cos(turn))
        robot[:2] += v * dt * np.array([np.cos(robot[2]), np.sin(robot[2])])
    return robot_goal


def _frame_state(agents: _Agents) -> FrameState:
    n = len(agents.ids)
    return FrameState(
        ids=np.array(agents.ids, dtype=np.int64),
        xy=np.array(agents.xy).reshape(n, 2),
        heading=np.array(agents.heading),
        leg_phase=np.array(agents.phase),
        speed=np.hypot(*np.array(agents.vel).reshape(n, 2).T),
    )


def _step(rng, cfg, scene: Scene, agents: _Agents, robot_xy: np.ndarray, dt: float) -> None:
    """Advance every person by ``dt``: goals, social forces, hard constraints, poses."""
    if not agents.ids:
        return
    keep = _update_goals(rng, cfg, scene, agents, dt)
    if not keep.all():
        agents.remove(keep)
        return _step(rng, cfg, scene, agents, robot_xy, dt) if len(agents.ids) else None
    xy = np.array(agents.xy)
    vel = np.array(agents.vel)
    kind = np.array(agents.kind)
    goal = np.array(agents.goal)
    v0 = np.array(agents.v0)
    walking = (kind == WALK) & (v0 > 0)
    force = _social_force(scene, agents, xy, vel, goal, v0, walking, robot_xy)
    new, vel = _move(scene, xy, vel, force, v0, walking, robot_xy, dt)
    _update_poses(rng, agents, kind, new, vel, dt)


def _update_goals(rng, cfg, scene: Scene, agents: _Agents, dt: float) -> np.ndarray:
    """Walkers' goal bookkeeping: reached -> pause a little or pick a new goal (or leave, when
    it was a door); timer out -> walk on to a new goal. (N,) mask of the people who stay."""
    xy = np.array(agents.xy)
    kind = np.array(agents.kind)
    goal = np.array(agents.goal)
    keep = np.ones(len(agents.ids), dtype=bool)
    for i in np.flatnonzero(kind == WALK).tolist():
        agents.timer[i] -= dt
        if np.hypot(*(goal[i] - xy[i])) < 0.5:
            if agents.exiting[i]:
                keep[i] = False
                continue
            if agents.v0[i] > 0 and rng.random() < 0.3:
                agents.v0[i] = 0.0  # pause at the goal
                agents.timer[i] = rng.uniform(1.0, 4.0)
            else:
                _new_walker_goal(rng, scene, agents, i)
        if agents.timer[i] <= 0:
            if agents.v0[i] == 0.0:
                agents.v0[i] = rng.uniform(*cfg.walk_speed)
            _new_walker_goal(rng, scene, agents, i)
    return keep


def _social_force(scene: Scene, agents: _Agents, xy, vel, goal, v0, walking, robot_xy):
    """(N, 2) social force (m/s^2): relaxation to the desired velocity, person-person repulsion
    (anisotropic: stronger for people ahead), obstacles, walls (not for people leaving by a
    door) and the robot."""
    n = len(xy)
    to_goal = goal - xy
    dist = np.maximum(np.hypot(to_goal[:, 0], to_goal[:, 1]), 1e-6)
    v_des = np.where(walking[:, None], to_goal / dist[:, None] * v0[:, None], 0.0)
    # standers drift back to their anchor
    v_des = np.where(walking[:, None], v_des, np.clip(0.8 * to_goal, -0.3, 0.3))
    force = (v_des - vel) / TAU

    # person-person repulsion, stronger for people ahead
    d = xy[:, None, :] - xy[None, :, :]
    r = np.hypot(d[..., 0], d[..., 1]) + np.eye(n) * 1e6
    nvec = d / r[..., None]
    mag = PUSH_A * np.exp((2 * BODY_RADIUS - r) / PUSH_B)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    e = np.where(speed[:, None] > 1e-3, vel / np.maximum(speed, 1e-3)[:, None], 0.0)
    cos_phi = -(e[:, None, :] * nvec).sum(-1)
    aniso = 0.3 + 0.7 * (1 + cos_phi) / 2
    force += ((mag * aniso)[..., None] * nvec).sum(1)

    # static obstacles, walls, robot
    if len(scene.static):
        odist, away = _obstacle_vectors(scene, xy)
        force += ((WALL_A * np.exp((BODY_RADIUS - odist) / WALL_B))[..., None] * away).sum(1)
    room = scene.room
    for axis, half in ((0, room.half_x), (1, room.half_y)):
        for sign in (1.0, -1.0):
            gap = half - sign * xy[:, axis]
            push = WALL_A * np.exp((BODY_RADIUS - gap) / WALL_B)
            push = np.where(agents_exiting_near_door(agents, walking), 0.0, push)
            force[:, axis] -= sign * push
    rd = xy - robot_xy
    rr = np.maximum(np.hypot(rd[:, 0], rd[:, 1]), 1e-6)
    force += (WALL_A * np.exp((ROBOT_RADIUS + BODY_RADIUS - rr) / WALL_B) / rr)[:, None] * rd
    return force


def _move(scene: Scene, xy, vel, force, v0, walking, robot_xy, dt):
    """Integrate the force with a speed cap, then push the new positions back into the room and
    out of obstacles and the robot. Returns (new (N, 2) positions, the (N, 2) velocity that
    moved them there)."""
    vel = vel + force * dt
    vmax = np.where(walking, 1.3 * np.maximum(v0, 0.3), 0.4)
    sp = np.hypot(vel[:, 0], vel[:, 1])
    vel *= np.minimum(1.0, vmax / np.maximum(sp, 1e-9))[:, None]
    new = xy + vel * dt
    # hard constraints: stay in the room and out of obstacles and the robot
    room = scene.room
    new[:, 0] = np.clip(new[:, 0], -room.half_x + 0.2, room.half_x - 0.2)
    new[:, 1] = np.clip(new[:, 1], -room.half_y + 0.2, room.half_y - 0.2)
    if len(scene.static):
        odist, away = _obstacle_vectors(scene, new)
        pen = np.clip(BODY_RADIUS * 0.8 - odist, 0, None)
        new += (pen[..., None] * away).sum(1)
    rd = new - robot_xy
    rr = np.maximum(np.hypot(rd[:, 0], rd[:, 1]), 1e-6)
    pen = np.clip(ROBOT_RADIUS + 0.25 - rr, 0, None)
    new += (pen / rr)[:, None] * rd
    return new, (new - xy) / dt


def _update_poses(rng, agents: _Agents, kind, new, vel, dt: float) -> None:
    """Store positions and velocities; advance the leg phase with the distance walked; turn the
    heading a quarter of the way to the walking direction (or jitter it, standing)."""
    sp = np.hypot(vel[:, 0], vel[:, 1])
    for i in range(len(new)):
        agents.xy[i] = new[i]
        agents.vel[i] = vel[i]
        agents.phase[i] = (agents.phase[i] + sp[i] * dt * 2 * np.pi / 1.3) % (2 * np.pi)
        if kind[i] == WALK and sp[i] > 0.15:
            want = np.arctan2(vel[i, 1], vel[i, 0])
        elif kind[i] == GROUP:
            want = agents.heading[i] + rng.normal(0, 0.02)
        else:
            want = agents.heading[i] + rng.normal(0, 0.03)
        turn = float(wrap_angle(want - agents.heading[i]))
        agents.heading[i] = float(wrap_angle(agents.heading[i] + 0.25 * turn))


def agents_exiting_near_door(agents: _Agents, walking: np.ndarray) -> np.ndarray:
    """Exiting walkers are not pushed back by the wall they are leaving through."""
    return np.array(agents.exiting, dtype=bool) & walking
