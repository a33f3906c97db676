"""SmcController FMU: Sliding-mode task-space controller.

A thin adapter: the FMI glue is TaskControllerSlave, the law auvmslib.controllers.SmcLaw
(registry key "smc", auvmslib.interface.CONTROLLERS).
"""
from auvmsfmi.controller_slave import TaskControllerSlave


class SmcController(TaskControllerSlave):
    def __init__(self, **kwargs):
        super().__init__("smc", **kwargs)
