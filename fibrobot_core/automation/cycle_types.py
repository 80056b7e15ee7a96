"""What a grasp cycle hands out: the proposal it waits on in supervised mode, the operator's
decision, its result, and its events (plain-Python signals)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from psygnal import Signal

from fibrobot_core.automation.targets import Candidate


@dataclass
class Proposal:
    """What the operator confirms in supervised mode: the target and its grasp
    points (the analysis frame, before the stage turn) by gripper."""

    mode: str
    candidate: Candidate
    points_um: dict[str, np.ndarray]
    points_px: dict[str, list[list[float]]]  # gripper -> (u, v) in each view
    warnings: list[str] = field(default_factory=list)
    params: Any = None  # the cycle's parameter tree (RunParams): what an override is checked against


@dataclass
class Decision:
    action: str  # "accept", "reject" or "override"
    points_um: dict[str, np.ndarray] | None = None  # override: the new points (from the override API)
    overrides: list = field(default_factory=list)  # the override records (displacement, warnings, forced)


@dataclass
class CycleResult:
    mode: str
    outcome: str  # "success", "failure", "nothing" (no graspable target), "aborted", "fault"
    cause: str | None
    cycle_s: float = 0.0  # clock time (simulated motion on a virtual clock) plus computation
    compute_s: float = 0.0  # the wall time of computation, compiling kernels not counted
    compile_s: float = 0.0  # the wall time spent compiling numba kernels (a cold compile cache)
    target: dict | None = None  # geometry of the target
    grasp_points_um: dict | None = None  # final, in each gripper's frame (tips)
    overrides: list = field(default_factory=list)
    break_force_mN: float | None = None
    steps: list[tuple[str, float]] = field(default_factory=list)  # (step, seconds)
    graspable: int = 0  # graspable objects seen at detection
    objects: int = 0
    safe_state: list[str] | None = None  # problems reaching the safe state (None: not needed)
    judge: list | None = None  # the simulated rig's verdicts, per gripper
    grips: list | None = None  # each gripper's close: the opening reached, whether it holds (GripResult.to_dict)
    params_hash: str | None = None  # the parameter tree it ran with (run_params.params_hash; the run folder's
    #                                 params/<hash>.toml holds the tree)
    # the chosen target's rules at its grasp points as detected (value, threshold, slack: RuleResult.to_dict)
    rules: list | None = None
    test: dict | None = None  # the force test run after the grasp (ForceTestResult.to_dict), if one was asked for
    test_curve: dict | None = field(default=None, repr=False)  # its sampled columns (the run folder's HDF5 file)

    def to_dict(self) -> dict:
        return {"mode": self.mode, "outcome": self.outcome, "cause": self.cause, "cycle_s": round(self.cycle_s, 3),
                "compute_s": round(self.compute_s, 4), "compile_s": round(self.compile_s, 4), "target": self.target,
                "grasp_points_um": self.grasp_points_um, "overrides": self.overrides,
                "break_force_mN": self.break_force_mN, "steps": [[n, round(s, 4)] for n, s in self.steps],
                "graspable": self.graspable, "objects": self.objects, "safe_state": self.safe_state,
                "judge": self.judge, "grips": self.grips, "params_hash": self.params_hash, "rules": self.rules,
                "test": self.test}


class SequenceEvents:
    """Plain-Python signals (the GUI re-emits them as Qt signals)."""

    step = Signal(str, int, int)  # step name, index, total
    progress = Signal(str, float)  # message, fraction of the cycle
    proposal = Signal(object)  # a Proposal waiting for the operator (supervised mode)
    detected = Signal(object)  # the cycle's Detection (its candidates in 3D), for a display
    target = Signal(object)  # the Candidate chosen, and again as re-imaged after the stage's turn
    finished = Signal(object)  # the CycleResult
    log = Signal(dict)  # every event, as the run folder's event log writes it


Supervisor = Callable[[Proposal], Decision]
