"""PidController FMU: PID task-space controller (thin adapter; the law is auvmslib.controllers.PidLaw)."""
from auvmsfmi.controller_slave import TaskControllerSlave
from auvmslib.controllers import PidLaw


class PidController(TaskControllerSlave):
    description = "PID task-space controller of the planar AUVMS end effector (Londhe et al. 2016, eq. 50)"

    def __init__(self, **kwargs):
        super().__init__(law=PidLaw, **kwargs)
