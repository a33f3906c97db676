"""RsiflcController FMU: Robust single-input fuzzy logic task-space controller.

A thin adapter: the FMI glue is TaskControllerSlave, the law auvmslib.controllers.RsiflcLaw
(registry key "rsiflc", auvmslib.interface.CONTROLLERS).
"""
from auvmsfmi.controller_slave import TaskControllerSlave


class RsiflcController(TaskControllerSlave):
    def __init__(self, **kwargs):
        super().__init__("rsiflc", **kwargs)
