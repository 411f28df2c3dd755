"""``besselnav replay``: a recorded robot's bag fed to a controller, and the commands it would have
sent written as ``replay.csv``, ``replay.mcap`` and ``replay.png`` (:mod:`besselnav.ros.replay`;
docs/ros2.md)."""

from __future__ import annotations

import argparse
import csv
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any


def add_parser(commands: Any, common: Callable[[argparse.ArgumentParser, str], None]) -> None:
    """Register ``replay`` with the sub-command parsers ``commands``."""
    from ..bench.names import CONTROLLER_NAMES

    replay = commands.add_parser(
        "replay",
        help="feed a recorded robot's ROS 2 bag to a controller and write the commands it "
        "would have sent",
        description="Read the odometry of BAG (a ROS 2 bag: an MCAP file or a rosbag2 "
        "directory), and its scans, goal and map where it has them, and give them, message by "
        "message, to the controller NAME as its readings; write the commands it would have sent "
        "as replay.csv, replay.mcap (/cmd_vel) and replay.png (against the commands recorded, "
        "where the bag has them). The robot moves as it was recorded: an open-loop check. Needs "
        f"the ros extra. Controllers: {', '.join(CONTROLLER_NAMES)}.",
    )
    replay.add_argument("bag", type=Path, metavar="BAG")
    replay.add_argument("--controller", required=True, metavar="NAME", help="the controller")
    replay.add_argument(
        "--topics",
        nargs="+",
        default=[],
        metavar="ROLE=TOPIC",
        help="topics of the roles odom, scan, goal, regions, cmd_vel (default: /odom, /scan, "
        "/goal_pose or /goal_point, /regions, /cmd_vel; a role named here must be in the bag)",
    )
    replay.add_argument(
        "--goal",
        type=float,
        nargs="+",
        default=None,
        metavar="X Y [THETA]",
        help="the goal (m, m, rad), instead of the bag's goal topic",
    )
    common(replay, "<bag name>-replay")
    replay.set_defaults(handler=run, options={"controller": "--controller"})


def run(args: argparse.Namespace) -> int:
    """``besselnav replay``: feed the bag to the controller; write the CSV, the bag, the figure."""
    from .. import _validation as check
    from ..bench.controllers import make_controller
    from ..io.output import output_directory
    from ..ros.replay import csv_rows, parse_topics, read_bag, replay, write_replay_bag
    from .figures import write_figures
    from .progress import Progress

    controller = make_controller(args.controller)  # an unknown name: before the bag is read
    topics = parse_topics(args.topics)
    given = {item.partition("=")[0] for item in args.topics}
    goal = None
    if args.goal is not None:
        if len(args.goal) not in (2, 3):
            raise check.ParameterError("--goal", "give X Y or X Y THETA")
        goal = (args.goal[0], args.goal[1], args.goal[2] if len(args.goal) == 3 else float("nan"))
    out = args.out if args.out is not None else Path(f"{args.bag.name.split('.')[0]}-replay")
    progress = Progress.from_args(args)
    with output_directory(out, "replay", args.force) as outputs:
        with progress.bar("reading the bag") as bar:
            recorded = read_bag(args.bag, {r: t for r, t in topics.items() if r in given})
            bar(1.0)
        with progress.bar(f"replaying to {controller.name}") as bar:
            replayed = replay(recorded, controller, goal)
            bar(1.0)

        def write_csv(path: Path) -> None:
            with path.open("w", newline="", encoding="utf-8") as stream:
                csv.writer(stream).writerows(csv_rows(replayed))

        outputs.add("replay.csv", write_csv)

        def write_bag(path: Path) -> None:
            write_replay_bag(replayed, path)

        outputs.add("replay.mcap", write_bag)
        from ..plots.replay import replay_figure  # matplotlib only for the figure

        shown_goal = goal or recorded.goal
        figure = partial(
            replay_figure,
            replayed.t,
            recorded.pose,
            replayed.commands,
            replayed.recorded_commands(),
            recorded.regions,
            None if shown_goal is None else (shown_goal[0], shown_goal[1]),
            f"{args.bag.name}: replayed to {controller.name}",
        )
        write_figures(outputs, progress, [("replay.png", figure)])
    ended = f", then the controller ended the run ({replayed.ending})" if replayed.ending else ""
    print(
        f"{len(replayed.commands)} of {len(recorded.t)} odometry messages replayed to "
        f"{controller.name}{ended}"
    )
    print(f"wrote {', '.join(str(p) for p in outputs.written)}")
    return 0
