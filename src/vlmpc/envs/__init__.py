"""Simulated worlds behind the `Env` / `Simulator` protocols; each registers itself in
`vlmpc.worlds` from its ``*_world`` module."""

from vlmpc.envs.base import Env, Simulator, StepOutcome

__all__ = ["Env", "Simulator", "StepOutcome"]
