"""The four task-space control laws: RSIFLC, CFLC, SMC and PID (paper eqs. 35-36, 49-51).

Each law maps the TaskState of auvmslib.control to the task force tau_ct and keeps its own
internal states (integrals, disturbance estimator), advanced by one explicit Euler step of the
communication step after the force is computed: the controllers are discrete-time. Internal
states are pairs of floats in `state` so that a host can save and restore them. The gains are
diagonal (K I2), so the laws act per task axis; vectors are pairs (x, y).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from .control import TaskState, mat2_vec
from .fuzzy import cflc_output, siflc_u
from .parameters import NONNEGATIVE, POSITIVE, param_field, validate_fields

AXES = (0, 1)  # task axes x, y


def _sign(value: float) -> float:
    return 1.0 if value > 0 else -1.0 if value < 0 else 0.0


@dataclass(frozen=True)
class RsiflcSettings:
    Kc: float = param_field(5.0, "N", "SIFLC output gain (Kc = Kc I2)", POSITIVE)
    Lambda: float = param_field(5.0, "1/s", "feed-forward and sliding-variable gain (Lambda I2)",
                                POSITIVE)
    Gamma: float = param_field(2.0, "kg/s", "disturbance-estimator gain (Gamma I2)", POSITIVE)
    chi: float = param_field(1.0, "1", "slope of the SIFLC switching line on the normalized "
                             "inputs (enters only 1/sqrt(1 + chi^2)); the physical slope of the "
                             "augmented line (24) is 2 Lambda: Lambda = chi_phys / 2", POSITIVE)
    k1: float = param_field(1.0, "s/m", "SIFLC input normalization (s in m/s -> ds): 1/V, V "
                            "the velocity error (m/s) mapped to 1; the position error mapped to "
                            "1 is then E = V / (2 Lambda)", POSITIVE)
    k2: float = param_field(1.0, "1", "SIFLC output scale", POSITIVE)
    upsilon0_x: float = param_field(0.0, "N", "initial estimator state Upsilon(0), x: the "
                                    "initial disturbance estimate at rest (the paper's random "
                                    "values; the orchestration can draw them, seeded)")
    upsilon0_y: float = param_field(0.0, "N", "initial estimator state Upsilon(0), y")


class RsiflcLaw:
    """Robust single-input fuzzy logic control, eqs. (24), (27), (35), (36), with the
    disturbance estimator corrected as in docs/paper.md so that
    d(taudis_hat)/dt = Gamma M_mu^-1 (tau_dis - taudis_hat)."""

    Settings = RsiflcSettings

    def __init__(self, settings: RsiflcSettings = RsiflcSettings()):
        self.settings = validate_fields(settings)
        self.state = {"integral_e": (0.0, 0.0),
                      "upsilon": (float(settings.upsilon0_x), float(settings.upsilon0_y))}

    def task_force(self, ts: TaskState, step: float) -> tuple[tuple, tuple]:
        """(tau_ct, taudis_hat); then advances the internal states by `step`."""
        k = self.settings
        integral, upsilon = self.state["integral_e"], self.state["upsilon"]
        lam, gamma = k.Lambda, k.Gamma
        scale = k.k1 / math.sqrt(1 + k.chi**2)
        # The augmented sliding variable (24) takes the place of edot + chi e in the signed
        # distance (19); normalized by k1, looked up in Table III, scaled back by k2.
        e, edot, mud, h_mu = ts.e, ts.edot, ts.mud, ts.H
        sliding = [edot[i] + 2 * lam * e[i] + lam**2 * integral[i] for i in AXES]
        u_siflc = [k.k2 * siflc_u(scale * s) for s in sliding]
        mudd_r = [ts.mudd_d[i] + 2 * lam * edot[i] + lam**2 * e[i] for i in AXES]
        dist_hat = (upsilon[0] + gamma * mud[0], upsilon[1] + gamma * mud[1])
        inertial = mat2_vec(ts.M_mu, mudd_r)
        force = (inertial[0] - k.Kc * u_siflc[0] - dist_hat[0] + h_mu[0],
                 inertial[1] - k.Kc * u_siflc[1] - dist_hat[1] + h_mu[1])
        # d(upsilon)/dt = -Gamma M_mu^-1 (tau_ct + upsilon + Gamma mud - H) + M_mu^-1 U
        estimator = mat2_vec(ts.M_mu_inv, (force[0] + dist_hat[0] - h_mu[0],
                                           force[1] + dist_hat[1] - h_mu[1]))
        correction = mat2_vec(ts.M_mu_inv, u_siflc)
        self.state = {
            "integral_e": (integral[0] + step * e[0], integral[1] + step * e[1]),
            "upsilon": (upsilon[0] + step * (-gamma * estimator[0] + correction[0]),
                        upsilon[1] + step * (-gamma * estimator[1] + correction[1]))}
        return force, dist_hat


@dataclass(frozen=True)
class CflcSettings:
    Kc: float = param_field(5.0, "N", "output gain: tau_ct = Kc U_CFLC (Kc I2)", POSITIVE)
    e_scale: float = param_field(0.1, "m", "position error mapped to the input range [-1, 1]",
                                 POSITIVE)
    edot_scale: float = param_field(0.1, "m/s", "velocity error mapped to the input range",
                                    POSITIVE)


class CflcLaw:
    """Conventional two-input fuzzy controller per task axis, eq. (49)."""

    Settings = CflcSettings

    def __init__(self, settings: CflcSettings = CflcSettings()):
        self.settings = validate_fields(settings)
        self.state = {}

    def task_force(self, ts: TaskState, step: float) -> tuple[tuple, tuple]:
        k = self.settings
        return (tuple(k.Kc * cflc_output(ts.e[i] / k.e_scale, ts.edot[i] / k.edot_scale)
                      for i in AXES), (0.0, 0.0))


@dataclass(frozen=True)
class SmcSettings:
    Ks1: float = param_field(2.0, "1/s", "SMC linear gain (Ks1 I2)", NONNEGATIVE)
    Ks2: float = param_field(3.0, "m/s2", "SMC switching gain (Ks2 I2)", NONNEGATIVE)
    sliding_lambda: float = param_field(1.0, "1/s", "sliding-surface slope lambda in "
                                        "sigma = edot + lambda e", POSITIVE)
    boundary_layer: float = param_field(0.0, "m/s", "boundary-layer width phi; 0 gives the "
                                        "paper's pure sign(sigma)", NONNEGATIVE)


class SmcLaw:
    """Sliding-mode control, eq. (51), with an optional boundary layer."""

    Settings = SmcSettings

    def __init__(self, settings: SmcSettings = SmcSettings()):
        self.settings = validate_fields(settings)
        self.state = {}

    def task_force(self, ts: TaskState, step: float) -> tuple[tuple, tuple]:
        k = self.settings
        reference = []
        for i in AXES:
            sigma = ts.edot[i] + k.sliding_lambda * ts.e[i]
            switching = (_sign(sigma) if k.boundary_layer == 0
                         else min(max(sigma / k.boundary_layer, -1.0), 1.0))
            reference.append(ts.mudd_d[i] + k.Ks1 * sigma + k.Ks2 * switching)
        inertial = mat2_vec(ts.M_mu, reference)
        return (inertial[0] + ts.H[0], inertial[1] + ts.H[1]), (0.0, 0.0)


@dataclass(frozen=True)
class PidSettings:
    KP: float = param_field(2.5, "N/m", "proportional gain", NONNEGATIVE)
    KI: float = param_field(3.5, "N/(m.s)", "integral gain", NONNEGATIVE)
    KD: float = param_field(1.0, "N.s/m", "derivative gain", NONNEGATIVE)
    force_limit: float = param_field(0.0, "N", "task-force limit per axis; 0: unlimited (the "
                                     "paper's plain form)", NONNEGATIVE)
    anti_windup: bool = param_field(False, "", "stop integrating while the force limit is "
                                    "active and the error would deepen it")


class PidLaw:
    """PID per task axis, eq. (50); optional force limit with conditional-integration
    anti-windup."""

    Settings = PidSettings

    def __init__(self, settings: PidSettings = PidSettings()):
        self.settings = validate_fields(settings)
        self.state = {"integral_e": (0.0, 0.0)}

    def task_force(self, ts: TaskState, step: float) -> tuple[tuple, tuple]:
        k = self.settings
        integral = self.state["integral_e"]
        force, integrated = [], []
        for i in AXES:
            f = k.KP * ts.e[i] + k.KI * integral[i] + k.KD * ts.edot[i]
            integrate = True
            if k.force_limit > 0:
                if k.anti_windup and abs(f) > k.force_limit:
                    integrate = _sign(ts.e[i]) != _sign(f)
                f = min(max(f, -k.force_limit), k.force_limit)
            force.append(f)
            integrated.append(integral[i] + step * ts.e[i] if integrate else integral[i])
        self.state = {"integral_e": tuple(integrated)}
        return tuple(force), (0.0, 0.0)


@dataclass
class ControllerOutput:
    thrust: tuple          # thruster commands T1..T4 [N]
    torque: tuple          # joint torque commands [N m]
    task_force: tuple      # tau_ct [N]
    ee_measured: tuple     # end-effector position from the measured state [m]
    dist_est: tuple        # estimated lumped disturbance [N] (RSIFLC; zeros elsewhere)


class TaskController:
    """A control law on the shared task-space machinery: one discrete-time controller."""

    def __init__(self, law, machinery):
        self.law, self.machinery = law, machinery

    def get_state(self) -> dict[str, list[float]]:
        """The law's internal states (copies, lists of floats), for saving and restoring."""
        return {name: [float(v) for v in value] for name, value in self.law.state.items()}

    def set_state(self, state: Mapping[str, Sequence[float]]) -> None:
        """Restore a get_state() (lists or arrays); raises ValueError if it does not fit."""
        expected = set(self.law.state)
        if set(state) != expected:
            raise ValueError(f"controller state must have exactly the entries {sorted(expected)}, "
                             f"got {sorted(state)}")
        restored = {name: tuple(float(v) for v in value) for name, value in state.items()}
        for name, value in restored.items():
            if len(value) != len(self.law.state[name]):
                raise ValueError(f"controller state '{name}' must have "
                                 f"{len(self.law.state[name])} entries, got {len(value)}")
        self.law.state = restored

    def checkpoint(self) -> dict:
        """What rollback() needs to undo the steps that follow: the law's state itself, not a
        copy (every law replaces its state at each step, it never changes it)."""
        return self.law.state

    def rollback(self, checkpoint: dict) -> None:
        """Return to a checkpoint() (of this controller)."""
        self.law.state = checkpoint

    def step(self, desired, measured, step: float) -> ControllerOutput:
        """Commands from the inputs at the start of a step (sequences of floats); advances
        the law's states."""
        task_state, terms = self.machinery.task_state(desired, measured)
        force, dist_est = self.law.task_force(task_state, step)
        command = self.machinery.command(force, desired, task_state, terms)
        return ControllerOutput(command.thrust, command.torque, force, task_state.mu, dist_est)
