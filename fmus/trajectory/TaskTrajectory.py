"""TaskTrajectory FMU: a thin pythonfmu adapter around auvmslib.trajectory.Trajectory."""
from auvmsfmi.slave import AuvmsSlave
from auvmslib import factories
from auvmslib.trajectory import Trajectory


class TaskTrajectory(AuvmsSlave):
    """Desired end-effector motion in the inertial frame (docs/interfaces.md): the paper's
    loop, a circle or a set point. Outputs are exact at each communication point, in the
    order (position, velocity, acceleration) x (x, y) of Trajectory.desired_values."""

    def make_model(self) -> Trajectory:
        return self.from_parameters(factories.trajectory)

    def initial_outputs(self):
        return self.model.desired_values(self.start_time)

    def step(self, current_time, step_size):
        return self.model.desired_values(current_time + step_size)

    def internal_state(self):
        return {}  # the motion is a function of time and the parameters
