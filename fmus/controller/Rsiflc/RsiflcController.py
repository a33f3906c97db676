"""RsiflcController FMU: Robust single-input fuzzy logic task-space controller (thin adapter; the law is auvmslib.controllers.RsiflcLaw)."""
from auvmsfmi.controller_slave import TaskControllerSlave
from auvmslib.controllers import RsiflcLaw


class RsiflcController(TaskControllerSlave):
    description = "Robust single-input fuzzy logic task-space controller of the planar AUVMS end effector (Londhe et al. 2016, eqs. 24, 27, 35, 36)"

    def __init__(self, **kwargs):
        super().__init__(law=RsiflcLaw, **kwargs)
