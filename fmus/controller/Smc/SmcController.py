"""SmcController FMU: Sliding-mode task-space controller (thin adapter; the law is auvmslib.controllers.SmcLaw)."""
from auvmsfmi.controller_slave import TaskControllerSlave
from auvmslib.controllers import SmcLaw


class SmcController(TaskControllerSlave):
    description = "Sliding-mode task-space controller of the planar AUVMS end effector (Londhe et al. 2016, eq. 51)"

    def __init__(self, **kwargs):
        super().__init__(law=SmcLaw, **kwargs)
