"""`vlmpc` CLI with one stop-gap for ur5_table (issue 17 parts 4-5 runs).

`vlmpc.data.effector._with_env` calls ``close()`` on the effector helper a world's
`EffectorSupport.make_env` returns; ur5_world's `_EffectorEnvs` (at 91c2c71) has none, so
`vlmpc train` and `vlmpc bench predictor` on a ur5_table store crash with AttributeError after
computing the effector boxes. This adds the missing method (closing the per-task envs) and
runs the CLI unchanged otherwise. Remove once `_EffectorEnvs.close` exists upstream.

    python docs/results/ur5_table/cli_shim.py train --data data/ur5_table ...
"""

from __future__ import annotations

import sys

from vlmpc.envs import ur5_world

if not hasattr(ur5_world._EffectorEnvs, "close"):

    def _close(self: ur5_world._EffectorEnvs) -> None:
        for env in self.envs.values():
            close = getattr(env, "close", None)
            if close is not None:
                close()
        self.envs.clear()
        self.active = None

    ur5_world._EffectorEnvs.close = _close  # type: ignore[attr-defined]

if __name__ == "__main__":
    from vlmpc.cli import main

    sys.exit(main(sys.argv[1:]))
