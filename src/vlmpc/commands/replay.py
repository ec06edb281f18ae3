"""`vlmpc replay EPISODE`: re-execute a recorded episode and report where it first diverges.

Rebuilds the episode's world from its record (no planner, no predictor, no VLM), resets to the
instance's start, executes the recorded exact actions (the zero-action step first) and compares
the SHA-256 of the state after every step with the recorded one. Prints one line per episode:
``identical over N steps ...`` or ``first diverges at step K: state hash X != Y; success
recorded A, replayed B``. Exit status: 0 identical, 1 diverged, 2 bad input (a missing file, not
an episode record, another instance than the recorded one, a version-1 record without exact
actions: replay its rounded actions with ``--rounded``, which compares each step's success).
EPISODE is an ``episode.json`` (or the ``vlmpc run --out`` folder holding it) or a `vlmpc eval`
episode file. Examples::

    vlmpc replay runs/push_red/episode.json
    vlmpc replay runs/eval/episodes/vlmpc/push_red/seed0-inst3.json --goals goals/robodesk
    vlmpc replay runs/eval/episodes/*/*/*.json          # one line each
    vlmpc replay old-run/episode.json --rounded         # a version-1 record
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("episodes", nargs="+", metavar="EPISODE", help="episode record(s) to replay")
    p.add_argument(
        "--goals", default=None, help="goal instances dir (default: the one the record names)"
    )
    p.add_argument(
        "--rounded",
        action="store_true",
        help="replay the actions rounded to 5 decimals (version-1 records have only these)",
    )


def run(args: argparse.Namespace) -> int:
    from vlmpc.evaluation.replay import replay_file

    if len(args.episodes) == 1:  # errors: one line from the CLI, exit 2
        result = replay_file(args.episodes[0], args.goals, rounded=args.rounded)
        print(result.line())
        return 0 if result.identical else 1
    status = 0
    for path in args.episodes:
        try:
            result = replay_file(path, args.goals, rounded=args.rounded)
        except ValueError as err:  # ReplayError included
            print(f"{path}: error: {err}", file=sys.stderr)
            status = 2
            continue
        print(f"{path}: {result.line()}")
        if not result.identical:
            status = max(status, 1)
    return status
