"""CflcController FMU: Conventional two-input fuzzy logic task-space controller.

A thin adapter: the FMI glue is TaskControllerSlave, the law auvmslib.controllers.CflcLaw
(registry key "cflc", auvmslib.interface.CONTROLLERS).
"""
from auvmsfmi.controller_slave import TaskControllerSlave


class CflcController(TaskControllerSlave):
    def __init__(self, **kwargs):
        super().__init__("cflc", **kwargs)
