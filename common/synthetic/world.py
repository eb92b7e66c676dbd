"""A continuous synthetic world: people walk in, join a conversational group, stand, then leave
for another group or walk out, each with one persistent id.

Why: a stream of independent scenes gives every frame new people, so nothing about identity over
time can be measured on it. Here the same actor keeps its id (``a0``, ``a1``, ...) from the frame
it walks in to the frame it walks out, and the truth groups are the formations the simulation
declares: the people standing at one formation spot (``group`` = the spot's index); anyone walking
between spots, or standing alone, is a singleton.

Coordinates are in the world (``odom``) frame, whose origin and axes are the robot's pose at
time 0 (x forward, y left, metres; ``theta`` CCW from +x). ``World.actors_seen_from(pose)`` moves
everyone into a robot frame for rendering. Every random draw comes from the world's own
generator, so a world is a pure function of its seed and parameters (how the robot moves, or what
the renderer draws, changes nothing in it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from common.camera import DEFAULT_CAMERA, CameraModel
from common.synthetic.layout import Box, Props, SceneActor, Wall, sample_appearance
from common.synthetic.robot_motion import RobotPose

WALK_SPEED_M_S = (0.7, 1.1)  # per person, uniform
STEP_LENGTH_M = 0.7  # one stride cycle covers two steps
STRIDE_AMPLITUDE_RAD = 0.4
ARRIVE_M = 0.12  # a person who walks to a slot stands once this close to it
SLOT_SPEED_M_S = 0.15  # how fast standing members shuffle as the formation resizes
SLOT_ANGLE_RATE = 0.35  # rad/s at which members spread out evenly round the o-space
SWAY_POSITION_M = 0.02  # standing people sway (an Ornstein-Uhlenbeck process with this sd)
SWAY_FACING_RAD = math.radians(5.0)
SWAY_TIME_S = 1.5  # correlation time of the sway
JOIN_FACING_RAD = math.radians(20.0)  # someone who arrived joins the formation once turned to it
AVOID_M = 0.75  # walkers steer round anyone closer than this
MIN_SPOT_GAP_M = 2.4
MAX_GROUP = 5


def formation_radius(members: int) -> float:
    """Radius of the circle a formation's members stand on (grows with the group, as in
    ``layout.sample_layout``)."""
    return 0.47 + 0.1 * max(members, 2)


@dataclass
class _Person:
    """The simulation's mutable state of one actor."""

    id: str
    x: float
    y: float
    heading: float
    speed: float
    appearance: dict
    state: str  # "walking" (to a spot or an exit) or "standing" (at a spot)
    spot: int | None = None  # the spot walked to or stood at; None = walking out
    exit: tuple[float, float] | None = None
    angle: float = 0.0  # slot angle round the spot's centre
    dwell_until: float = 0.0
    phase: float = 0.0  # stride phase while walking
    joined: bool = False  # standing at the spot and turned to its o-space: a member of the formation
    sway: np.ndarray = field(default_factory=lambda: np.zeros(3))  # dx, dy, dtheta


@dataclass(frozen=True)
class WorldConfig:
    """How busy the world is. ``population`` is the (min, max) number of people the arrivals keep
    it between; ``dwell_s`` how long someone stands in a group; ``regroup`` the chance that a person
    leaving a group walks to another one rather than out; ``pass_through`` the chance that a
    newcomer only crosses the room."""

    spots: int = 3
    population: tuple[int, int] = (6, 10)
    arrivals_per_min: float = 6.0
    dwell_s: tuple[float, float] = (20.0, 50.0)
    regroup: float = 0.4
    pass_through: float = 0.15
    distance: tuple[float, float] = (3.0, 6.0)
    furniture: int = 1


class World:
    """``step(dt)`` advances the simulation; ``actors()`` gives everyone as ``SceneActor`` in the
    world frame (``group`` = the spot index of people standing in a formation of two or more)."""

    def __init__(self, seed: int = 0, config: WorldConfig | None = None, camera: CameraModel = DEFAULT_CAMERA) -> None:
        self.config = config or WorldConfig()
        if self.config.spots < 1:
            raise ValueError(f"World: need at least one formation spot, got {self.config.spots}")
        lo, hi = self.config.population
        if not 0 <= lo <= hi:
            raise ValueError(f"World: population must be (min, max) with 0 <= min <= max, got {self.config.population}")
        self.rng = np.random.default_rng(seed)
        self.camera = camera
        self.half_fov = math.atan((camera.width / 2) / camera.fx)
        self.time_s = 0.0
        self._next_id = 0
        self.spots = self._place_spots()
        self.props = self._place_props()
        self.people: list[_Person] = []
        self._formation_count = [0] * len(self.spots)  # formations each spot has held so far
        self._formed = [False] * len(self.spots)
        self._populate()
        self._update_formations()

    # -- set-up ---------------------------------------------------------------------------------

    def _place_spots(self) -> list[tuple[float, float]]:
        """Formation centres in the robot's initial view, one per sector of bearing (so that no
        formation stands hidden behind another), far enough apart for five people each."""
        near, far = self.config.distance
        k = self.config.spots
        for _ in range(400):
            spots: list[tuple[float, float]] = []
            for i in range(k):
                x = float(self.rng.uniform(near, far))
                limit = self.half_fov - 0.08 - 0.5 * math.atan(formation_radius(3) / x)
                sector = 2 * limit / k
                bearing = -limit + sector * (i + 0.5) + float(self.rng.uniform(-0.2, 0.2)) * sector
                spots.append((x, x * math.tan(bearing)))
            if all(math.dist(a, b) >= MIN_SPOT_GAP_M for i, a in enumerate(spots) for b in spots[i + 1 :]):
                return spots
        raise ValueError(f"World: could not place {k} formation spots {MIN_SPOT_GAP_M} m apart in view")

    def _place_props(self) -> Props:
        """A room round the robot (back, two sides, behind) and low furniture away from the spots and paths."""
        far = self.config.distance[1] + float(self.rng.uniform(1.5, 3.0))
        side = far * math.tan(self.half_fov) + float(self.rng.uniform(1.0, 2.0))
        colour = lambda lo, hi: tuple(int(c) for c in self.rng.integers(lo, hi, 3))  # noqa: E731
        walls = (
            Wall((far, 0.0), (-1.0, 0.0), colour(120, 235)),  # type: ignore[arg-type]
            Wall((0.0, side), (0.0, -1.0), colour(100, 235)),  # type: ignore[arg-type]
            Wall((0.0, -side), (0.0, 1.0), colour(100, 235)),  # type: ignore[arg-type]
            Wall((-2.5, 0.0), (1.0, 0.0), colour(100, 235)),  # type: ignore[arg-type]
        )
        boxes: list[Box] = []
        for _ in range(self.config.furniture):
            for _attempt in range(50):
                x = float(self.rng.uniform(1.5, far - 0.8))
                y = float(self.rng.uniform(-side + 0.8, side - 0.8))
                clear = all(math.hypot(x - sx, y - sy) > formation_radius(MAX_GROUP) + 1.2 for sx, sy in self.spots)
                if clear and abs(y) > x * math.tan(self.half_fov) * 0.7:  # by the side, off the walkways
                    hz = float(self.rng.uniform(0.25, 0.42))
                    half = (float(self.rng.uniform(0.2, 0.45)), float(self.rng.uniform(0.2, 0.6)), hz)
                    boxes.append(Box((x, y, hz), half, float(self.rng.uniform(-math.pi, math.pi)), colour(40, 200)))  # type: ignore[arg-type]
                    break
        return Props(tuple(boxes), walls, colour(90, 180))  # type: ignore[arg-type]

    def _new_person(self, x: float, y: float, state: str) -> _Person:
        person = _Person(
            id=f"a{self._next_id}",
            x=x,
            y=y,
            heading=0.0,
            speed=float(self.rng.uniform(*WALK_SPEED_M_S)),
            appearance=sample_appearance(self.rng, walking=False),
            state=state,
        )
        self._next_id += 1
        return person

    def _populate(self) -> None:
        """Time 0: each spot already holds a formation of two to four (part-way through its dwell)."""
        lo, hi = self.config.population
        budget = int(self.rng.integers(lo, hi + 1))
        for s, (cx, cy) in enumerate(self.spots):
            k = min(int(self.rng.integers(2, 5)), budget)
            if k < 2:
                break
            budget -= k
            start = float(self.rng.uniform(-math.pi, math.pi))
            radius = formation_radius(k)
            for j in range(k):
                angle = start + 2 * math.pi * j / k + float(self.rng.normal(0, 0.15))
                p = self._new_person(cx + radius * math.cos(angle), cy + radius * math.sin(angle), "standing")
                p.spot, p.angle = s, angle
                p.heading = angle + math.pi
                p.joined = True
                p.dwell_until = float(self.rng.uniform(0.0, self.config.dwell_s[1]))
                self.people.append(p)

    # -- the rules ------------------------------------------------------------------------------

    def _members(self, spot: int) -> list[_Person]:
        return [p for p in self.people if p.spot == spot and p.state == "standing"]

    def _headed(self, spot: int) -> list[_Person]:
        return [p for p in self.people if p.spot == spot]

    def _choose_spot(self, exclude: int | None = None) -> int | None:
        """A spot with room, the emptier ones likelier (people join small groups more readily)."""
        options = [s for s in range(len(self.spots)) if s != exclude and len(self._headed(s)) < MAX_GROUP]
        if not options:
            return None
        weights = np.array([MAX_GROUP + 1 - len(self._headed(s)) for s in options], dtype=float)
        return int(options[int(self.rng.choice(len(options), p=weights / weights.sum()))])

    def _exit_point(self, x: float) -> tuple[float, float]:
        """Somewhere out of the robot's initial view, at a side of the room."""
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        ex = float(np.clip(x + self.rng.uniform(-1.5, 1.5), 1.5, self.config.distance[1]))
        return ex, side * (ex * math.tan(self.half_fov) + 1.2)

    def _free_angle(self, spot: int, joiner: _Person) -> float:
        """Where a newcomer joins: the middle of the widest gap between the members, or, for the
        first one, the side facing where they come from."""
        cx, cy = self.spots[spot]
        taken = sorted(math.remainder(p.angle, 2 * math.pi) for p in self._headed(spot) if p is not joiner)
        if not taken:
            return math.atan2(joiner.y - cy, joiner.x - cx)
        gaps = [(taken[(i + 1) % len(taken)] - a) % (2 * math.pi) or 2 * math.pi for i, a in enumerate(taken)]
        i = int(np.argmax(gaps))
        return taken[i] + gaps[i] / 2

    def _send(self, person: _Person, spot: int | None) -> None:
        person.state = "walking"
        person.joined = False
        person.spot = spot
        if spot is None:
            person.exit = self._exit_point(person.x)
        else:
            person.exit = None
            person.angle = self._free_angle(spot, person)

    def _arrivals(self, dt: float) -> None:
        lo, hi = self.config.population
        n = len(self.people)
        rate = self.config.arrivals_per_min / 60.0 * (3.0 if n < lo else 1.0)
        if n >= hi or self.rng.random() >= rate * dt:
            return
        ex, ey = self._exit_point(float(self.rng.uniform(*self.config.distance)))
        person = self._new_person(ex, ey, "walking")
        self.people.append(person)
        spot = None if self.rng.random() < self.config.pass_through else self._choose_spot()
        if spot is None:
            person.state, person.spot = "walking", None
            person.exit = (float(np.clip(ex + self.rng.uniform(-1.5, 1.5), 1.5, self.config.distance[1])), -ey)
        else:
            self._send(person, spot)

    def _slot(self, person: _Person) -> tuple[float, float]:
        assert person.spot is not None
        cx, cy = self.spots[person.spot]
        r = formation_radius(len(self._headed(person.spot)))
        return cx + r * math.cos(person.angle), cy + r * math.sin(person.angle)

    def _spread(self, dt: float) -> None:
        """Members of each formation drift towards even spacing round its o-space."""
        for s in range(len(self.spots)):
            group = sorted(self._headed(s), key=lambda p: math.remainder(p.angle, 2 * math.pi))
            k = len(group)
            if k < 2:
                continue
            angles = [math.remainder(p.angle, 2 * math.pi) for p in group]
            for i, p in enumerate(group):
                if p.state != "standing":
                    continue
                before = angles[i - 1] - (2 * math.pi if i == 0 else 0.0)
                after = angles[(i + 1) % k] + (2 * math.pi if i == k - 1 else 0.0)
                middle = (before + after) / 2 if k > 2 else angles[i - 1] + math.pi
                delta = math.remainder(middle - angles[i], 2 * math.pi)
                p.angle = angles[i] + float(np.clip(delta, -SLOT_ANGLE_RATE * dt, SLOT_ANGLE_RATE * dt))

    def _walk(self, person: _Person, target: tuple[float, float], dt: float) -> float:
        """Move towards ``target`` round the others; returns the distance left."""
        dx, dy = target[0] - person.x, target[1] - person.y
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            return 0.0
        ux, uy = dx / dist, dy / dist
        for other in self.people:
            if other is person:
                continue
            ox, oy = person.x - other.x, person.y - other.y
            d = math.hypot(ox, oy)
            if 1e-6 < d < AVOID_M and dist > 0.6:
                push = (AVOID_M - d) / AVOID_M
                ux, uy = ux + 1.5 * push * ox / d, uy + 1.5 * push * oy / d
        norm = math.hypot(ux, uy) or 1.0
        step = min(person.speed * dt, dist)
        person.x += step * ux / norm
        person.y += step * uy / norm
        want = math.atan2(uy, ux)
        person.heading += float(np.clip(math.remainder(want - person.heading, 2 * math.pi), -4.0 * dt, 4.0 * dt))
        person.phase += 2 * math.pi * step / (2 * STEP_LENGTH_M)
        return dist - step

    def _sway(self, person: _Person, dt: float) -> None:
        a = math.exp(-dt / SWAY_TIME_S)
        sd = np.array([SWAY_POSITION_M, SWAY_POSITION_M, SWAY_FACING_RAD]) * math.sqrt(1 - a * a)
        person.sway = a * person.sway + sd * self.rng.standard_normal(3)

    def step(self, dt: float) -> None:
        """Advance the world by ``dt`` seconds."""
        if not dt > 0:
            raise ValueError(f"World.step: dt must be > 0 s, got {dt}")
        self.time_s += dt
        self._arrivals(dt)
        self._spread(dt)
        gone: list[_Person] = []
        for p in self.people:
            self._sway(p, dt)
            if p.state == "standing":
                assert p.spot is not None
                sx, sy = self._slot(p)
                d = math.hypot(sx - p.x, sy - p.y)
                if d > 1e-9:
                    move = min(SLOT_SPEED_M_S * dt, d)
                    p.x += move * (sx - p.x) / d
                    p.y += move * (sy - p.y) / d
                cx, cy = self.spots[p.spot]
                face = math.atan2(cy - p.y, cx - p.x)
                p.heading += float(np.clip(math.remainder(face - p.heading, 2 * math.pi), -2.0 * dt, 2.0 * dt))
                p.joined = p.joined or abs(math.remainder(face - p.heading, 2 * math.pi)) < JOIN_FACING_RAD
                if self.time_s >= p.dwell_until:
                    regroup = self.rng.random() < self.config.regroup
                    self._send(p, self._choose_spot(exclude=p.spot) if regroup else None)
            elif p.spot is not None:
                if self._walk(p, self._slot(p), dt) < ARRIVE_M:
                    p.state = "standing"
                    lo, hi = self.config.dwell_s
                    p.dwell_until = self.time_s + float(self.rng.uniform(lo, hi))
            else:
                assert p.exit is not None
                if self._walk(p, p.exit, dt) < 0.05:
                    gone.append(p)
        self.people = [p for p in self.people if p not in gone]
        self._update_formations()

    def _update_formations(self) -> None:
        """A spot's formation exists while two or more people have joined it; when it dissolves and
        later forms again, that is a new formation (a new key)."""
        for s in range(len(self.spots)):
            formed = sum(1 for p in self.people if p.joined and p.spot == s) >= 2
            if formed and not self._formed[s]:
                self._formation_count[s] += 1
            self._formed[s] = formed

    def formation_key(self, spot: int) -> str:
        """The identity of the formation now at ``spot`` (``"f<spot>.<n>"``: its n-th formation), so
        that a true group can be followed through members joining and leaving."""
        return f"f{spot}.{self._formation_count[spot]}"

    # -- views ----------------------------------------------------------------------------------

    def actors(self) -> list[SceneActor]:
        """Everyone as ``SceneActor``s in the world frame. ``group`` is the spot of people who have
        joined its formation (arrived and turned to its o-space) with at least one other; the
        renderer keeps the visible groups of two or more."""
        joined: dict[int, int] = {}
        for p in self.people:
            if p.joined and p.spot is not None:
                joined[p.spot] = joined.get(p.spot, 0) + 1
        out = []
        for p in self.people:
            in_group = p.joined and p.spot is not None and joined[p.spot] >= 2
            walking = p.state == "walking"
            stride = STRIDE_AMPLITUDE_RAD * math.sin(p.phase) if walking else p.appearance["stride"]
            dx, dy, dth = p.sway if not walking else (0.0, 0.0, 0.0)
            look = {**p.appearance, "walking": walking, "stride": float(stride)}
            if walking:
                look["arm_swing"] = float(-0.7 * stride)
            out.append(
                SceneActor(
                    id=p.id,
                    x=float(p.x + dx),
                    y=float(p.y + dy),
                    theta=float(math.remainder(p.heading + dth, 2 * math.pi)),
                    group=p.spot if in_group else None,
                    o_space=self.spots[p.spot] if in_group and p.spot is not None else None,
                    **look,
                )
            )
        return out

    def actors_seen_from(self, pose: RobotPose) -> list[SceneActor]:
        """Everyone in the frame of a robot at ``pose`` (world frame), for rendering."""
        out = []
        for a in self.actors():
            x, y, theta = to_robot_frame(pose, a.x, a.y, a.theta)
            out.append(replace(a, x=x, y=y, theta=theta))
        return out

    def props_seen_from(self, pose: RobotPose) -> Props:
        """The room and furniture in the frame of a robot at ``pose``."""
        walls = []
        for w in self.props.walls:
            x, y, _ = to_robot_frame(pose, w.point[0], w.point[1], 0.0)
            nx, ny, _ = to_robot_frame(RobotPose(yaw=pose.yaw), w.normal[0], w.normal[1], 0.0)
            walls.append(replace(w, point=(x, y), normal=(nx, ny)))
        boxes = []
        for b in self.props.boxes:
            x, y, yaw = to_robot_frame(pose, b.centre[0], b.centre[1], b.yaw)
            boxes.append(replace(b, centre=(x, y, b.centre[2]), yaw=yaw))
        return Props(tuple(boxes), tuple(walls), self.props.floor_colour)


def to_robot_frame(pose: RobotPose, x: float, y: float, theta: float) -> tuple[float, float, float]:
    """A world-frame point and direction as seen by a robot at ``pose``."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = x - pose.x, y - pose.y
    return c * dx + s * dy, -s * dx + c * dy, float(math.remainder(theta - pose.yaw, 2 * math.pi))


__all__ = ["World", "WorldConfig", "formation_radius", "to_robot_frame"]
