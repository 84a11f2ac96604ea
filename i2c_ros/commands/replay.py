"""``i2c-ros replay BAG``: republish a recorded run, or replay its states into a fresh planner.

See :mod:`i2c_ros.ros.replay.bag_player` for how messages are published and
:mod:`i2c_ros.ros.replay.planner_replay` for how ``--planner`` starts and compares the planner.
Both need ROS 2 (rclpy and the message packages); without them the command fails with one
line (exit code 2).
"""
from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import threading

from i2c_ros.commands import CommandError

HELP = 'republish a recorded bag on ROS topics, or feed its states to a fresh planner'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Declare the options of ``replay``."""
    parser.add_argument('bag', metavar='BAG', help='an .mcap file or a rosbag2 directory')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='speed factor of the recorded timing (default 1)')
    parser.add_argument('--loop', action='store_true', help='repeat until interrupted')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='replay only these topics (with or without the leading slash)')
    parser.add_argument('--wait', type=float, default=2.0, metavar='SECONDS',
                        help='wait at most this long for subscribers before starting '
                             '(default 2)')
    parser.add_argument('--planner', action='store_true',
                        help='feed the recorded states to a fresh planner node (private '
                             'ROS_DOMAIN_ID, recorded parameters) and compare its commands')
    parser.add_argument('--planner-command', metavar='CMD',
                        help='with --planner: run CMD (a shell-quoted command line) '
                             'instead of the i2c_ros planner node')
    parser.add_argument('--domain-id', type=int, metavar='ID',
                        help='with --planner: the private ROS domain id (default: a free '
                             'one from 100-230, locked while the replay runs)')
    parser.add_argument('--task', metavar='TASK',
                        help='with --planner: the task, a built-in, a plugin or '
                             'package.module:factory (default: the recorded task, else from '
                             'the joint names)')
    parser.add_argument('--startup-timeout', type=float, default=60.0, metavar='SECONDS',
                        help='with --planner: how long to wait for the planner (default 60)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')


def _warn(text: str) -> None:
    print(f'i2c-ros replay: warning: {text}', file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Replay the bag as asked and print what was done."""
    from i2c_ros.bag.reader import BagError

    try:
        from i2c_ros.ros.replay.bag_player import replay_bag
        from i2c_ros.ros.replay.planner_replay import replay_planner
    except ModuleNotFoundError as err:
        if (err.name or '').startswith('i2c_ros'):
            raise
        raise CommandError(f'replay needs ROS 2 (rclpy and the message packages): {err}') from None
    if args.planner:
        if args.loop or args.topics:
            raise CommandError('--planner replays the state topic once; drop --loop/--topics')
        command = shlex.split(args.planner_command) if args.planner_command else None
        if args.domain_id is not None and not 0 <= args.domain_id <= 232:
            raise CommandError(f'--domain-id must be in 0..232, got {args.domain_id}')
        try:
            comparison = replay_planner(args.bag, rate=args.rate, task_name=args.task,
                                    domain_id=args.domain_id, planner_command=command,
                                    startup_timeout_s=args.startup_timeout, warn=_warn)
        except BagError as err:
            raise CommandError(str(err)) from None
        out = comparison.to_dict()
        if args.json:
            print(json.dumps(out, default=str))
        else:
            print(f"planner replay on ROS_DOMAIN_ID={out['domain_id']}: task {out['task']}, "
                  f"{out['states_sent']} states sent, {out['fresh_commands']} commands "
                  f"received, {out['matched']} compared with the recording")
            print(f"difference fresh - recorded: rms {out['rms']} (all {out['rms_all']}), "
                  f"max abs {out['max_abs']}")
        return 0
    if args.planner_command or args.domain_id is not None:
        raise CommandError('--planner-command and --domain-id need --planner')
    stop = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        result = replay_bag(args.bag, rate=args.rate, loop=args.loop, topics=args.topics,
                            wait_s=args.wait, warn=_warn, stop=stop)
    except BagError as err:
        raise CommandError(str(err)) from None
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    result.interrupted = result.interrupted or stop.is_set()
    if args.json:
        print(json.dumps(result.to_dict(), default=str))
    else:
        total = sum(result.published.values())
        print(f'published {total} messages in {result.wall_s:.2f} s '
              f'({result.loops} loop{"s" if result.loops != 1 else ""})'
              + (' - interrupted' if result.interrupted else ''))
        for name, count in sorted(result.published.items()):
            print(f'  {name}: {count}')
    return 0
