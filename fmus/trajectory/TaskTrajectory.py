"""TaskTrajectory FMU: a thin pythonfmu adapter around auvmslib.trajectory.Trajectory."""
from dataclasses import fields

from pythonfmu import Fmi2Causality
from pythonfmu.default_experiment import DefaultExperiment

from auvmsfmi.slave import AuvmsSlave
from auvmslib.parameters import ParameterError
from auvmslib.trajectory import Trajectory, TrajectorySettings

# Output name, unit and meaning, in the order (position, velocity, acceleration) x (x, y).
OUTPUTS = (("xd", "m", "desired end-effector x position"),
           ("yd", "m", "desired end-effector y position"),
           ("vxd", "m/s", "desired end-effector x velocity"),
           ("vyd", "m/s", "desired end-effector y velocity"),
           ("axd", "m/s2", "desired end-effector x acceleration"),
           ("ayd", "m/s2", "desired end-effector y acceleration"))
OUTPUT_NAMES = tuple(name for name, _, _ in OUTPUTS)


class TaskTrajectory(AuvmsSlave):
    """Desired end-effector motion in the inertial frame (interfaces.md): the paper's loop,
    a circle or a set point. Outputs are exact at each communication point."""

    description = ("Desired end-effector trajectory of the planar AUVMS: the loop of Londhe "
                   "et al. 2016, eqs. (47)-(48), a circle or a set point")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=180.0, step_size=0.01)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, unit, meaning in OUTPUTS:
            self.declare(name, Fmi2Causality.output, 0.0, unit, meaning)
        for f in fields(TrajectorySettings):
            self.declare(f.name, Fmi2Causality.parameter, f.default, f.metadata["unit"],
                         f.metadata["description"], f.metadata["requirement"])
        self.trajectory = None
        self.start_time = 0.0

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = start_time

    def _trajectory_from_parameters(self) -> Trajectory:
        try:
            return Trajectory(TrajectorySettings(**{f.name: self.values[f.name]
                                                    for f in fields(TrajectorySettings)}))
        except ParameterError as error:
            self.fail(str(error))

    def exit_initialization_mode(self):
        self.trajectory = self._trajectory_from_parameters()
        self._publish(self.start_time)

    def internal_state(self):
        # The motion is a function of time and the parameters: only the start time evolves.
        return {"start_time": self.start_time, "initialized": self.trajectory is not None}

    def restore_internal_state(self, state):
        self.start_time = float(state["start_time"])
        self.trajectory = self._trajectory_from_parameters() if state["initialized"] else None

    def step(self, current_time, step_size):
        self._publish(current_time + step_size)

    def _publish(self, t):
        self.values.update(zip(OUTPUT_NAMES, self.trajectory.desired_values(t)))
