"""`vlmpc view RUN_OR_EPISODE`: a recorded episode as a Rerun recording, opened in the viewer.

RUN_OR_EPISODE is a `vlmpc run --out` folder (or its ``episode.json``), a `vlmpc eval` episode
file, or a `vlmpc eval` run folder (every episode, each its own recording). The episode is
re-executed in its rebuilt world for the camera frames, as `vlmpc replay` does (``--goals``
names the goal folder when it moved); where the world cannot be rebuilt, the frames of
``episode.mp4`` stand in. Each step shows what the record holds: the plan's candidate costs,
S_t and tracked boxes, w_D, the actions, the interventions, the latency per stage, and the
per-step figure (best and worst predicted videos). The live ``--view`` of `vlmpc run` shows the
predicted frames themselves. Needs the ``view`` extra (``pip install 'vlmpc[view]'``; without it
one line, exit 2). Examples::

    vlmpc view runs/push_red                       # the native viewer
    vlmpc view runs/push_red --web                 # the web viewer on localhost:9090
    vlmpc view runs/eval --out runs/eval.rrd       # one .rrd per episode, no viewer
    vlmpc view runs/eval/episodes/vlmpc/push_red/seed1-inst3.json --goals goals/robodesk
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", metavar="RUN_OR_EPISODE", help="run folder or episode record")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--out", default=None, metavar="FILE.rrd", help="write a recording; open no viewer"
    )
    where.add_argument("--web", action="store_true", help="serve the web viewer on localhost")
    p.add_argument(
        "--goals", default=None, help="goal instances dir (default: the one the record names)"
    )


def run(args: argparse.Namespace) -> int:
    from vlmpc.view.cli import open_viewer
    from vlmpc.view.recorded import episode_files, view_episode
    from vlmpc.view.target import parse_target

    spec = args.out if args.out is not None else ("web" if args.web else "native")
    flag = "--out" if args.out is not None else "--view"
    parse_target(spec, flag)  # a bad --out first, before the episodes are looked for
    files = episode_files(args.source)
    viewer = open_viewer(spec, "vlmpc view", several=len(files) > 1, flag=flag, figure=True)
    if viewer is None:
        return 2
    try:
        names = [view_episode(path, viewer, args.goals) for path in files]
    finally:
        viewer.close()
    shown = names[0] if len(names) == 1 else f"{len(names)} episodes"
    if args.out is not None:
        print(
            f"wrote {shown} to {args.out}" + (" (one file per episode)" if len(names) > 1 else "")
        )
    else:
        print(f"sent {shown} to the {'web' if args.web else 'native'} viewer")
    viewer.wait()
    return 0
