"""How close a simulated person follows the robot: a faster walker comes up from behind.

A 2.8 m wide corridor; the robot drives straight along its centre line at `--robot-speed`
(0.7 m/s, the TurtleBot 2 top speed); a person starts `--gap` metres behind it on the same
line, walking at `--person-speed` (0.86 m/s, the overtaking scene that showed tailgating) to a
waypoint far ahead. Prints one JSON object per `robot_margin` value: the minimum centre to
centre distance, and the mean distance over the last 10 s (the following distance once the
person has settled behind the robot, or passed it).

    .venv/bin/python benchmarks/overtaking.py [--margins 0.0 0.3 0.5]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from vlm_social_nav.sim.pedestrians import PedestrianConfig
from vlm_social_nav.sim.scenario import parse_scenario
from vlm_social_nav.sim.world import World, WorldConfig
from vlm_social_nav.types import Command


def corridor(person_speed: float, gap: float, seconds: float):
    length = 40.0
    return parse_scenario(
        {
            "name": "overtaking",
            "expected": "none",
            "timeout": seconds,
            "map": {
                "walls": [
                    {"segment": [-5.0, 1.4, length, 1.4]},
                    {"segment": [-5.0, -1.4, length, -1.4]},
                ]
            },
            "robot": {"start": [0.0, 0.0, 0.0], "goal": [length - 2.0, 0.0]},
            "pedestrians": [
                {
                    "start": [-gap, 0.0],
                    "waypoints": [[length - 1.0, 0.0]],
                    "speed": [person_speed, person_speed],
                    "behavior": "SocialForce",
                }
            ],
        },
        source="overtaking",
    )


def follow(
    margin: float, robot_speed: float, person_speed: float, gap: float, seconds: float
) -> dict:
    config = WorldConfig(pedestrians=PedestrianConfig(robot_margin=margin))
    world = World(corridor(person_speed, gap, seconds), config)
    world.reset(0)
    distances, ahead = [], []
    for _ in range(round(seconds / world.dt)):
        world.step(Command(v=robot_speed, w=0.0))
        p = world.pedestrians[0]
        r = world.robot
        distances.append(float(np.hypot(p.x - r.x, p.y - r.y)))
        ahead.append(p.x > r.x)
    world.close()
    last = distances[-round(10.0 / world.dt) :]
    return {
        "robot_margin_m": margin,
        "min_centre_distance_m": round(min(distances), 3),
        "last_10s_mean_distance_m": round(float(np.mean(last)), 3),
        "person_passed": bool(ahead[-1]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--margins", type=float, nargs="+", default=[0.0, 0.3])
    parser.add_argument("--robot-speed", type=float, default=0.7, help="[m/s]")
    parser.add_argument("--person-speed", type=float, default=0.86, help="[m/s]")
    parser.add_argument("--gap", type=float, default=3.0, help="start behind the robot [m]")
    parser.add_argument("--seconds", type=float, default=40.0, help="run time [s]")
    args = parser.parse_args()
    for margin in args.margins:
        print(
            json.dumps(follow(margin, args.robot_speed, args.person_speed, args.gap, args.seconds))
        )


if __name__ == "__main__":
    main()
