"""CflcController FMU: Conventional two-input fuzzy logic task-space controller (thin adapter; the law is auvmslib.controllers.CflcLaw)."""
from auvmsfmi.controller_slave import TaskControllerSlave
from auvmslib.controllers import CflcLaw


class CflcController(TaskControllerSlave):
    description = "Conventional two-input fuzzy logic task-space controller of the planar AUVMS end effector (Londhe et al. 2016, eq. 49)"

    def __init__(self, **kwargs):
        super().__init__(law=CflcLaw, **kwargs)
