"""TaskTrajectory FMU: a thin pythonfmu adapter around auvmslib.trajectory.Trajectory."""
from auvmsfmi.slave import AuvmsSlave
from auvmslib import factories
from auvmslib.signals import TRAJECTORY_OUTPUTS, names
from auvmslib.trajectory import Trajectory

# In the order (position, velocity, acceleration) x (x, y) of Trajectory.desired_values.
OUTPUT_NAMES = names(TRAJECTORY_OUTPUTS)


class TaskTrajectory(AuvmsSlave):
    """Desired end-effector motion in the inertial frame (docs/interfaces.md): the paper's
    loop, a circle or a set point. Outputs are exact at each communication point."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.trajectory = None
        self.start_time = 0.0

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = start_time

    def _trajectory_from_parameters(self) -> Trajectory:
        return self.from_parameters(factories.trajectory)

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
