"""Robots: the contract a real arm fills, the safety layer it goes through, and the adapters.

The contract (`vlmpc.robots.base`):

- `Robot`: ``name``, a named ``action_space``, ``observation_features`` (name -> shape),
  ``connect()``, ``observe() -> RobotObservation`` (uint8 (H, W, 3) RGB image,
  ``proprio["tool_position"]`` (3,) metres in the base frame, ``timestamp`` on
  ``time.monotonic()`` at capture), ``act(action (A,)) -> the action actually applied``,
  ``stop()`` (halt now, callable from anywhere), ``disconnect()``, ``is_connected``.
- `Camera`: ``connect()``, ``read() -> CameraFrame(image, timestamp)``, ``disconnect()``,
  ``resolution`` (height, width).
- Errors: `RobotError`; `ConnectionRefused` names host, port and what to check; `SafetyStop`
  names the check that fired and its values; `StopSignal` (`StopSigint`, `StopSigterm`) ends a
  run that a signal stopped.
- `RobotWrapper`: a Robot that forwards the contract to another; `SafeRobot`, `DryRunRobot` and
  the fault injectors override what they change.

Modules: ``registry`` (`RobotSpec`, `register`, `get_robot`, `make_robot`: every robot
registers itself; plugins through the entry-point group ``vlmpc.robots`` or ``VLMPC_ROBOTS``),
``safety`` (`SafeRobot`), ``limits`` (`SafetyConfig`, the `UR5_TABLETOP` preset,
`Intervention`), ``guards`` (the watchdog and the signal handlers), ``env`` (`RobotEnv`: a robot
through the episode loop's env interface), ``sim`` (`SimulatedRobot`: any vlmpc world as a
Robot), ``dry_run`` (`DryRunRobot`), ``faults`` (fault injectors for tests and rehearsals),
``extras`` (the one import guard), ``tool_space`` (the (dx, dy, dz, grip) action shared with the
simulated UR5 world). Packages: ``ur/`` (robot "ur": ``config`` `URConfig`, ``robot`` `URRobot`
through ur_rtde, extra ``ur``; ``gripper``), ``cameras/`` (``make_camera``; ``opencv``,
``realsense`` (extra ``realsense``), ``frames``).

Every real arm is built by ``make_robot("ur", URConfig(host=...), "opencv:0")``, which wraps it in
`SafeRobot`: its ``connect`` installs the SIGINT / SIGTERM handlers (stop, then disconnect,
then `StopSignal`), its watchdog and stop-on-error guard every ``observe`` and ``act``, and its
``disconnect`` always stops first; ``with make_robot(...) as robot:`` connects and disconnects
around a block. `vlmpc run --robot` connects it before the episode and disconnects after.
"""

from vlmpc.robots.base import (
    Camera,
    CameraFrame,
    ConnectionRefused,
    Robot,
    RobotError,
    RobotObservation,
    RobotWrapper,
    SafetyStop,
)
from vlmpc.robots.limits import UR5_TABLETOP, Intervention, SafetyConfig
from vlmpc.robots.safety import SafeRobot
from vlmpc.robots.sim import SimulatedRobot

__all__ = [
    "UR5_TABLETOP",
    "Camera",
    "CameraFrame",
    "ConnectionRefused",
    "Intervention",
    "Robot",
    "RobotError",
    "RobotObservation",
    "RobotWrapper",
    "SafeRobot",
    "SafetyConfig",
    "SafetyStop",
    "SimulatedRobot",
]
