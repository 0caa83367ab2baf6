"""A Rerun recording (.rrd) of an episode or a bag replay: what the robot saw and decided.

`RerunLog` is the per-tick observer of `eval.runner.EpisodeRunner` and of
`replay.bag.replay_bag`: called once per tick with (obs, command, policy, step), it logs on
two timelines, `tick` (the tick's index) and `time` (the episode's or the bag's time [s]):

    world/walls, world/doors     the map (static): wall segments, door zones as closed outlines
    world/start, world/goal      start (static) and goal (static in an episode, per tick in a
                                 replay, where the goal is the recorded pose ahead)
    world/robot                  the robot's position (radius static, from the map)
    world/robot/heading          an arrow along its heading
    world/robot/path             the path so far (one growing line strip)
    world/people                 the people (simulator truth): positions, radii, labels "id N"
    world/tracks                 the policy's people tracks (where it tracks people): positions,
                                 radii, labels "track N", velocity arrows
    world/lidar                  the obstacle points the planner saw, world frame
    world/plan/candidates        the DWA rollouts from the robot, coloured by total cost from
                                 green (lowest) to red (highest); inadmissible ones grey
    world/plan/chosen            the chosen rollout
    camera/image                 the camera frame, at the ticks where one was rendered
    camera/image/detections      the detector's boxes, labelled with kind and track id
    vlm/events                   one text entry per VLM query event: the prompt when a query
                                 starts, the answer, a failure or a dropped advice
    plots/cmd_v, plots/cmd_w     the command [m/s], [rad/s]

An entity logged at one tick and absent at the next (people, lidar points, plan, boxes) is
cleared there, so the viewer never shows a stale plan; the camera keeps its last frame.

Nothing is rendered for the recording: in `vsn run` the camera is rendered only when the
policy looked at it (or for --video, --bag), and only those frames are logged. The file is
written through `io.atomic_path`: a failed run leaves no .rrd. Rerun is imported when a
recording is opened; without the `viz` extra that raises InputError with one line
(`RERUN_MISSING`). The recording's row ids carry wall-clock time, so two recordings of one
episode hold the same data but are not byte-identical files.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.io import InputError, atomic_path
from vlm_social_nav.types import Command, Detection, DoorZone, Observation, QueryEvent

RERUN_MISSING = (
    "--rerun needs the rerun-sdk package (the viz extra): pip install 'vlm-social-nav[viz]'"
)
CLEARED_EACH_TICK = (  # per-tick entities cleared at a tick that has none
    "world/people",
    "world/tracks",
    "world/tracks/velocity",
    "world/lidar",
    "world/plan/candidates",
    "world/plan/chosen",
    "camera/image/detections",
)
GREY = (160, 160, 160)


class RerunConfig(FiniteModel):
    """How a recording looks and how big it gets."""

    model_config = ConfigDict(extra="forbid")

    application_id: str = Field("vlm_social_nav", description="Rerun application id")
    jpeg_quality: int | None = Field(
        90, ge=1, le=100, description="camera frames as JPEG of this quality; None: raw RGB"
    )
    marker_radius: float = Field(
        0.05, gt=0, description="radius of lidar and start/goal points [m]"
    )
    line_radius: float = Field(0.01, gt=0, description="half-width of candidate rollouts [m]")
    rollout_points: int = Field(
        6,
        ge=2,
        description="points per drawn candidate rollout, the robot's position and the end "
        "included, evenly spaced in time (the default planner's 861 rollouts of 26 points "
        "would be 180 kB a tick); the chosen rollout is drawn whole",
    )
    chosen_radius: float = Field(0.03, gt=0, description="half-width of the chosen rollout [m]")
    heading_length: float = Field(0.4, gt=0, description="length of the heading arrow [m]")


def import_rerun() -> ModuleType:
    """The `rerun` module; InputError(RERUN_MISSING) when the viz extra is not installed."""
    try:
        import rerun
    except ModuleNotFoundError as exc:
        raise InputError(RERUN_MISSING) from exc
    return rerun


def cost_colors(total: np.ndarray, admissible: np.ndarray) -> np.ndarray:
    """(K, 3) uint8 colours: admissible candidates from green (lowest total) to red (highest),
    linearly in the total cost; inadmissible ones (and non-finite totals) grey."""
    total = np.asarray(total, dtype=float)
    ok = np.asarray(admissible, dtype=bool) & np.isfinite(total)
    colors = np.tile(np.array(GREY, dtype=np.uint8), (len(total), 1))
    if ok.any():
        low, high = float(total[ok].min()), float(total[ok].max())
        share = (total[ok] - low) / (high - low) if high > low else np.zeros(int(ok.sum()))
        colors[ok, 0] = np.round(255 * share).astype(np.uint8)
        colors[ok, 1] = np.round(255 * (1 - share)).astype(np.uint8)
        colors[ok, 2] = 0
    return colors


def event_text(event: QueryEvent, prompt: str | None) -> str:
    """One VLM query event as the text of its timeline entry."""
    if event.event == "query_started":
        cues = ", ".join(event.cues or ()) or "none"
        head = f"query started (cues: {cues}; v={event.v:.2f} m/s, w={event.w:.2f} rad/s)"
        return head if prompt is None else f"{head}\nprompt:\n{prompt}"
    if event.event == "query_answered":
        parsed = (
            f" -> {event.behavior.direction} / {event.behavior.speed}" if event.behavior else ""
        )
        return (
            f"answer (asked at t={event.t_start:.2f} s, {event.latency_s:.2f} s): "
            f"{event.answer!r}{parsed}"
        )
    if event.event == "query_failed":
        return f"query failed ({event.kind}): {event.message}"
    return f"advice dropped: {event.reason}"


def _unwrap(policy: Any) -> Any:
    """The policy that plans: a wrapper (ros.record.BagRecorder) holds it as `.policy`."""
    while not hasattr(policy, "last_plan") and hasattr(policy, "policy"):
        policy = policy.policy
    return policy


def _prompt_for(policy: Any, event: QueryEvent) -> str | None:
    """The prompt the advisor sent for a query_started event (None without an advisor)."""
    advisor = getattr(policy, "advisor", None)
    if getattr(advisor, "last_prompt", None) is not None:
        return advisor.last_prompt  # asked at this tick: the prompt as sent
    config = getattr(getattr(advisor, "config", None), "prompt", None)
    if config is None or event.v is None or event.w is None:
        return None
    from vlm_social_nav.social.prompt import build_prompt

    return build_prompt(event.v, event.w, config)


def _as_detection(item: Detection | dict[str, Any]) -> Detection:
    return item if isinstance(item, Detection) else Detection.from_dict(item)


def _as_event(item: QueryEvent | dict[str, Any]) -> QueryEvent:
    return item if isinstance(item, QueryEvent) else QueryEvent.from_dict(item)


class RerunLog:
    """Writes one .rrd file; use as a context manager and pass it as the runner's observer.

        with RerunLog(path) as log:
            record = EpisodeRunner(..., observer=log).run(seed)
            log.log_map(record.walls, record.doors, record.start, record.goal,
                        record.robot_radius)

    The file appears under `path` when the block ends without an exception.
    """

    def __init__(self, path: str | Path, config: RerunConfig | None = None) -> None:
        self.path = Path(path)
        self.config = config or RerunConfig()
        self.rr = import_rerun()
        self.ticks = 0
        self._stack: contextlib.ExitStack | None = None
        self._rec: Any = None
        self._path_xy: list[tuple[float, float]] = []
        self._logged: set[str] = set()  # per-tick entities logged at the previous tick
        self._last_plan: Any = None

    # -- the file ------------------------------------------------------------------------------
    def __enter__(self) -> RerunLog:
        stack = contextlib.ExitStack()
        tmp = stack.enter_context(atomic_path(self.path))
        self._rec = self.rr.RecordingStream(self.config.application_id)
        self._rec.save(tmp)
        self._stack = stack
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        rec, stack = self._rec, self._stack
        self._rec = self._stack = None
        if rec is not None:
            rec.flush()
            rec.disconnect()  # the file sink is closed: the temp file is complete
        if stack is not None:
            stack.__exit__(exc_type, exc, tb)  # renamed on success, removed on an exception

    def _log(self, entity: str, value: Any, static: bool = False) -> None:
        if self._rec is None:
            raise ValueError(f"RerunLog({self.path}) is not open: use it in a with block")
        self._rec.log(entity, value, static=static)

    # -- static content ------------------------------------------------------------------------
    def log_map(
        self,
        walls: Sequence[Sequence[float]],
        doors: Sequence[DoorZone],
        start: tuple[float, float] | None = None,
        goal: tuple[float, float] | None = None,
        robot_radius: float | None = None,
    ) -> None:
        """The map, static: walls (x1, y1, x2, y2) [m], door zones, start, goal, the robot's
        radius [m] (drawn at every tick). May be called before or after the ticks."""
        rr, c = self.rr, self.config
        if walls:
            strips = np.asarray(walls, dtype=float).reshape(-1, 2, 2)
            self._log("world/walls", rr.LineStrips2D(strips, colors=[(0, 0, 0)]), static=True)
        if doors:
            outlines = [[*d.polygon(), d.polygon()[0]] for d in doors]
            labels = [f"door {d.id}" for d in doors]
            strip = rr.LineStrips2D(outlines, colors=[(107, 174, 214)], labels=labels)
            self._log("world/doors", strip, static=True)
        if start is not None:
            point = rr.Points2D([start], radii=c.marker_radius * 2, colors=[(31, 119, 180)])
            self._log("world/start", point, static=True)
        if goal is not None:
            point = rr.Points2D([goal], radii=c.marker_radius * 2, colors=[(44, 160, 44)])
            self._log("world/goal", point, static=True)
        if robot_radius is not None:
            self._log("world/robot", rr.Points2D.from_fields(radii=[robot_radius]), static=True)

    # -- one tick ------------------------------------------------------------------------------
    def __call__(self, obs: Observation, command: Command, policy: Any, step: Any) -> None:
        """Log one tick. `step` is the runner's StepRecord or the replay's ReplayTick: its
        detections and query events (objects or their dicts) and, in the simulator, its
        pedestrians are logged; the plan is the policy's `last_plan` when it is new."""
        rr, c = self.rr, self.config
        rec = self._rec
        if rec is None:
            raise ValueError(f"RerunLog({self.path}) is not open: use it in a with block")
        rec.set_time("tick", sequence=self.ticks)
        rec.set_time("time", duration=float(obs.t))
        self.ticks += 1
        logged: set[str] = set()
        s = obs.state

        self._log("world/robot", rr.Points2D([(s.x, s.y)], colors=[(214, 39, 40)]))
        heading = (c.heading_length * math.cos(s.theta), c.heading_length * math.sin(s.theta))
        self._log("world/robot/heading", rr.Arrows2D(origins=[(s.x, s.y)], vectors=[heading]))
        self._path_xy.append((float(s.x), float(s.y)))
        self._log("world/robot/path", rr.LineStrips2D([self._path_xy], colors=[(214, 39, 40)]))
        if not hasattr(step, "pedestrians"):  # a bag replay: the goal moves with the tick
            goal = rr.Points2D([obs.goal], radii=c.marker_radius * 2, colors=[(44, 160, 44)])
            self._log("world/goal", goal)
        self._log("plots/cmd_v", rr.Scalars(float(command.v)))
        self._log("plots/cmd_w", rr.Scalars(float(command.w)))

        people = list(getattr(step, "pedestrians", None) or ())
        if people:
            self._log(
                "world/people",
                rr.Points2D(
                    [(p.x, p.y) for p in people],
                    radii=[p.radius for p in people],
                    labels=[f"id {p.id}" for p in people],
                    colors=[(255, 127, 14) if p.gesturing else (127, 127, 127) for p in people],
                ),
            )
            logged.add("world/people")
        tracks = list(getattr(step, "tracks", None) or ())
        if tracks:
            xy = [(p.x, p.y) for p in tracks]
            labels = [f"track {p.id}" for p in tracks]
            blue = (31, 119, 180)
            self._log(
                "world/tracks",
                rr.Points2D(
                    xy, radii=[p.radius for p in tracks], labels=labels, colors=[blue] * len(xy)
                ),
            )
            velocity = rr.Arrows2D(origins=xy, vectors=[(p.vx, p.vy) for p in tracks])
            self._log("world/tracks/velocity", velocity)
            logged.update({"world/tracks", "world/tracks/velocity"})
        if len(obs.obstacles):
            points = rr.Points2D(np.asarray(obs.obstacles)[:, :2], radii=c.marker_radius)
            self._log("world/lidar", points)
            logged.add("world/lidar")

        planner = _unwrap(policy)
        plan = getattr(planner, "last_plan", None)
        if plan is not None and plan is not self._last_plan:  # the runner's final step has none
            self._last_plan = plan
            self._log_plan(plan, (float(s.x), float(s.y)))
            logged.update(("world/plan/candidates", "world/plan/chosen"))

        if obs.has_image:  # only the frames that were rendered anyway
            image = rr.Image(obs.image())
            if c.jpeg_quality is not None:
                image = image.compress(jpeg_quality=c.jpeg_quality)
            self._log("camera/image", image)
        detections = [_as_detection(d) for d in getattr(step, "detections", None) or ()]
        if detections:
            self._log(
                "camera/image/detections",
                rr.Boxes2D(
                    array=[d.box for d in detections],
                    array_format=rr.Box2DFormat.XYXY,
                    labels=[
                        d.kind if d.track_id is None else f"{d.kind} {d.track_id}"
                        for d in detections
                    ],
                ),
            )
            logged.add("camera/image/detections")

        for event in (_as_event(q) for q in getattr(step, "queries", None) or ()):
            level = rr.TextLogLevel.WARN if event.event == "query_failed" else rr.TextLogLevel.INFO
            prompt = _prompt_for(planner, event) if event.event == "query_started" else None
            self._log("vlm/events", rr.TextLog(event_text(event, prompt), level=level))

        for entity in self._logged - logged:
            self._log(entity, rr.Clear(recursive=False))
        self._logged = logged

    def _log_plan(self, plan: Any, origin: tuple[float, float]) -> None:
        rr, c = self.rr, self.config
        poses = np.asarray(plan.trajectories, dtype=float)  # (K, T, 3)
        start = np.broadcast_to(np.asarray(origin, dtype=float), (len(poses), 1, 2))
        strips = np.concatenate([start, poses[:, :, :2]], axis=1)  # (K, T + 1, 2)
        keep = np.unique(np.linspace(0, strips.shape[1] - 1, c.rollout_points).round().astype(int))
        colors = cost_colors(plan.total, plan.admissible)
        candidates = rr.LineStrips2D(strips[:, keep], colors=colors, radii=c.line_radius)
        self._log("world/plan/candidates", candidates)
        chosen = strips[plan.best_index]
        self._log(
            "world/plan/chosen",
            rr.LineStrips2D([chosen], colors=[(31, 119, 180)], radii=c.chosen_radius),
        )
