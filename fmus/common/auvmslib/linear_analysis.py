"""Linear analysis of the closed task loop: task inertia, Routh-Hurwitz and eigenvalues.

Three models of the same loop, from the simplest to the one that is simulated:

1. Per task axis (an eigenvector of the task inertia Lambda, scalar gains): the PID's loop
   Lambda_i s^3 + KD s^2 + KP s + KI, stable (Routh-Hurwitz) iff Lambda_i < KP KD / KI
   (pid_inertia_limit, cubic_is_hurwitz, pid_axis_poles).
2. The ideal task loop with the full 2x2 Lambda (e'' = -Lambda^-1 tau_ct, the model exact, no
   lags, continuous time): state (int e, e, edot), 6 eigenvalues (pid_task_loop_matrix).
3. The sampled closed loop as the co-simulation runs it (auvmslib.closed_loop: a controller
   step every h from the measured state, the plant integrating with the previous step's
   commands, its actuator and sensor lags, the full 5-DOF model with the null-space term):
   the Jacobian of the one-step map at a set-point equilibrium, by central differences
   (sampled_loop_jacobian), and its eigenvalues z as continuous-time equivalents
   s = ln(z) / h (continuous_equivalent). State: the plant's 26 states (less those of lags
   set to 0), the 6 commands held over the next step and the control law's internal states
   (2 for the PID): 34 for the PID with every lag.

At rest with an exact model the three agree to the effect of sampling and lags; the tests
(tests/test_linear_analysis.py) check that they predict what the simulation does.
"""
from __future__ import annotations

import cmath
import math

import numpy as np

from .controllers import TaskController
from .parameters import PlantParameters
from .plant import SENSOR, STATE_NAMES, STATE_SIZE, THRUST, TORQUE, AuvmsPlantModel
from .tuning import task_inertia


def task_inertia_matrix(params: PlantParameters, q) -> np.ndarray:
    """Lambda(q) = (J M^-1 J^T)^-1 as a 2x2 array."""
    return np.array(task_inertia(params, q))


def task_inertia_eigenvalues(params: PlantParameters, q) -> np.ndarray:
    """The eigenvalues of Lambda(q), ascending (kg)."""
    return np.linalg.eigvalsh(task_inertia_matrix(params, q))


# -- per axis --------------------------------------------------------------------------------
def pid_inertia_limit(KP: float, KI: float, KD: float) -> float:
    """The largest task inertia for which Lambda s^3 + KD s^2 + KP s + KI is stable:
    KP KD / KI (infinite without integral action)."""
    return math.inf if KI == 0 else KP * KD / KI


def cubic_is_hurwitz(a3: float, a2: float, a1: float, a0: float) -> bool:
    """Routh-Hurwitz for a3 s^3 + a2 s^2 + a1 s + a0, a3 > 0: all roots in the open left
    half plane iff every coefficient is positive and a2 a1 > a3 a0."""
    return a3 > 0 and a2 > 0 and a1 > 0 and a0 > 0 and a2 * a1 > a3 * a0


def pid_axis_poles(inertia: float, KP: float, KI: float, KD: float) -> np.ndarray:
    """The roots of inertia s^3 + KD s^2 + KP s + KI (1/s), sorted by real part."""
    roots = np.roots([inertia, KD, KP, KI])
    return roots[np.argsort(-roots.real, kind="stable")]


# -- the ideal task loop ---------------------------------------------------------------------
def pid_task_loop_matrix(inertia, KP: float, KI: float, KD: float) -> np.ndarray:
    """A of x' = A x, x = (int e, e, edot) per axis, for tau_ct = KP e + KI int e + KD edot
    acting on e'' = -Lambda^-1 tau_ct (a fixed desired point, the model exact)."""
    inverse = np.linalg.inv(np.asarray(inertia, float))
    a = np.zeros((6, 6))
    a[0:2, 2:4] = np.eye(2)
    a[2:4, 4:6] = np.eye(2)
    a[4:6, 0:2], a[4:6, 2:4], a[4:6, 4:6] = -KI * inverse, -KP * inverse, -KD * inverse
    return a


def eigenvalues_by_real_part(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues, the rightmost first."""
    values = np.linalg.eigvals(matrix)
    return values[np.argsort(-values.real, kind="stable")]


# -- the sampled loop as simulated -----------------------------------------------------------
class SampledLoop:
    """The closed loop's one-step map x_{k+1} = F(x_k) at a fixed desired point, for a plant
    and a controller (auvmslib.factories builds both from parameter values). x is the plant's
    state without the states of lags that are switched off (a lag of 0 leaves its state
    unused and constant), the commands the plant will apply over the next step and the
    law's states (names in `names`); `start` is x as given (evaluating F moves the plant and
    the controller)."""

    def __init__(self, plant: AuvmsPlantModel, controller: TaskController, desired, step: float):
        self.plant, self.controller, self.step_size = plant, controller, float(step)
        self.desired = tuple(float(v) for v in desired)
        self.law_states = sorted(controller.law.state)
        self.law_sizes = [len(controller.law.state[n]) for n in self.law_states]
        p = plant.params
        lags = ((THRUST, p.T_thruster), (TORQUE, p.T_motor), (SENSOR, p.T_sensor))
        dropped = {i for part, lag in lags if lag == 0 for i in range(STATE_SIZE)[part]}
        self.plant_indices = [i for i in range(STATE_SIZE) if i not in dropped]
        self.held = list(plant.state)
        self.names = (tuple(STATE_NAMES[i] for i in self.plant_indices)
                      + tuple(f"thrust_cmd_{i + 1}" for i in range(4)) + ("tau_cmd_1", "tau_cmd_2")
                      + tuple(f"{n}[{i}]" for n, size in zip(self.law_states, self.law_sizes)
                              for i in range(size)))
        self.start = self.current()

    def current(self) -> np.ndarray:
        """x of the plant and controller as they are."""
        law = [v for n in self.law_states for v in self.controller.law.state[n]]
        state = self.plant.state
        return np.array([state[i] for i in self.plant_indices] + list(self.plant.thrust_cmd)
                        + list(self.plant.torque_cmd) + law)

    def __call__(self, x) -> np.ndarray:
        """F(x): one controller step from the measured state, the plant's step with the held
        commands (the Jacobi exchange of auvmslib.closed_loop)."""
        x = [float(v) for v in x]
        n = len(self.plant_indices)
        state = list(self.held)
        for i, value in zip(self.plant_indices, x[:n]):
            state[i] = value
        snapshot = self.plant.snapshot()
        snapshot.update(state=state, thrust_cmd=x[n:n + 4], torque_cmd=x[n + 4:n + 6], time=0.0)
        self.plant.restore(snapshot)
        offset, law = n + 6, {}
        for name, size in zip(self.law_states, self.law_sizes):
            law[name] = x[offset:offset + size]
            offset += size
        self.controller.set_state(law)
        output = self.controller.step(self.desired, self.plant.measured_values(), self.step_size)
        self.plant.step(self.step_size)
        law_new = [v for name in self.law_states for v in self.controller.law.state[name]]
        state = self.plant.state
        return np.array([state[i] for i in self.plant_indices] + list(output.thrust)
                        + list(output.torque) + law_new)


def sampled_loop_jacobian(loop: SampledLoop, x0=None, perturbation: float = 1e-6) -> np.ndarray:
    """dF/dx at x0 (default: the loop's start) by central differences."""
    x0 = loop.start if x0 is None else np.asarray(x0, float)
    columns = []
    for i in range(len(x0)):
        delta = np.zeros_like(x0)
        delta[i] = perturbation
        columns.append((loop(x0 + delta) - loop(x0 - delta)) / (2.0 * perturbation))
    return np.array(columns).T


def set_point_loop(plant: AuvmsPlantModel, controller: TaskController, step: float) -> SampledLoop:
    """The loop holding the plant's end effector where it starts: desired = its initial
    end-effector position, at rest. An equilibrium (zero commands) when the plant starts at
    rest in the controller's null-space rest pose, without current, disturbance or noise."""
    (x, y), _ = plant.end_effector()
    return SampledLoop(plant, controller, (x, y, 0.0, 0.0, 0.0, 0.0), step)


def continuous_equivalent(z, step: float) -> complex:
    """s = ln(z) / h of a discrete-time eigenvalue z (-inf for z = 0)."""
    return complex(-math.inf) if z == 0 else cmath.log(z) / step


def damping_ratio(s: complex) -> float:
    """zeta = -Re(s) / |s| of a continuous-time pole (1 for a pole at 0 or -inf)."""
    magnitude = abs(s)
    if magnitude == 0 or math.isinf(magnitude):
        return 1.0
    return -s.real / magnitude


def loop_poles(jacobian: np.ndarray, step: float) -> np.ndarray:
    """The continuous-time equivalents of the eigenvalues of a one-step map, the rightmost
    first."""
    poles = np.array([continuous_equivalent(z, step) for z in np.linalg.eigvals(jacobian)])
    return poles[np.argsort(-poles.real, kind="stable")]


def oscillatory_damping(poles, minimum_frequency: float = 1e-3) -> float:
    """The smallest damping ratio of the poles with an imaginary part (1 if none)."""
    ratios = [damping_ratio(s) for s in poles if abs(s.imag) > minimum_frequency]
    return min(ratios, default=1.0)
