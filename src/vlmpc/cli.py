"""`vlmpc`: Vision-Language Model Predictive Control from the command line.

Examples::

    vlmpc run --task push_red --predictor dmvfn --out runs/push_red   # one VLMPC episode
    vlmpc eval --tasks all --instances 30 --method vlmpc --out runs/eval
    vlmpc report runs/eval
    vlmpc view runs/push_red                                           # Rerun (vlmpc[view])
    vlmpc goals --out goals/robodesk                                   # VP² task instances
    vlmpc collect --out data/robodesk --episodes 600 --workers 2
    vlmpc train --data data/robodesk --out checkpoints/robodesk --minutes 40
    vlmpc import lerobot ~/datasets/pusht --camera observation.image --out data/pusht
    vlmpc bench env | predictor | planner | tracking
"""

# Each subcommand lives in vlmpc.commands.<name> and exposes add_arguments(parser) and
# run(args) -> int; its module docstring is its --help description. Command modules import
# heavy libraries (torch, mujoco) inside run(), so building the parser stays fast.

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from collections.abc import Sequence

# name -> one-line help; the module vlmpc.commands.<name> implements it.
COMMANDS: dict[str, str] = {
    "episode": "run one episode of a world's scripted solver (video + JSON record)",
    "goals": "generate or verify task instances (start states, goal images, goal states)",
    "collect": "record training episodes for the video predictor",
    "train": "train or fine-tune DMVFN-Act",
    "run": "run VLMPC on one episode",
    "eval": "run a benchmark suite (resumable)",
    "report": "tables and plots from an eval run directory",
    "replay": "re-execute a recorded episode; report the first step where it diverges",
    "view": "open a recorded run or episode in the Rerun viewer (needs vlmpc[view])",
    "bench": "benchmarks: env, predictor, planner",
    "import": "convert a public robot dataset (LeRobot layout) into a training store",
}
# commands whose module is not vlmpc.commands.<name> ("import" is a Python keyword)
_MODULES: dict[str, str] = {"import": "import_lerobot"}


def _module(name: str) -> str:
    return f"vlmpc.commands.{_MODULES.get(name, name)}"


def _available() -> dict[str, str]:
    found = {}
    for name, help_text in COMMANDS.items():
        if importlib.util.find_spec(_module(name)) is not None:
            found[name] = help_text
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vlmpc",
        description="Vision-Language Model Predictive Control (VLMPC, RSS 2024).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__,
    )
    parser.add_argument("--version", action="version", version="vlmpc 0.1.0")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_text in _available().items():
        module = importlib.import_module(_module(name))
        command = sub.add_parser(
            name,
            help=help_text,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(command)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # OpenMP threads that spin while waiting slow torch several-fold on shared cores (measured
    # ~7x at load 8 on 2 cores); set before any command imports torch.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    # Freed activations returned to the OS and page-faulted back each step cost a rollout 1.9x
    # on CPU (docs/results/predictor-speed.md); keep them. VLMPC_MALLOC=system opts out.
    from vlmpc.devices import keep_freed_memory

    keep_freed_memory()
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    module = importlib.import_module(_module(args.command))
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, KeyError) as err:
        print(f"vlmpc {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
