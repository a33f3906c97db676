"""PidController FMU: PID task-space controller.

A thin adapter: the FMI glue is TaskControllerSlave, the law auvmslib.controllers.PidLaw
(registry key "pid", auvmslib.interface.CONTROLLERS).
"""
from auvmsfmi.controller_slave import TaskControllerSlave


class PidController(TaskControllerSlave):
    def __init__(self, **kwargs):
        super().__init__("pid", **kwargs)
