"""The SSP 1.0 co-simulation master on FMPy's FMI 2.0 Co-Simulation API: it runs a system
that orchestration/ssp/reader.py has read and checked.

    with SspSystem("build/ssp/auvms_rsiflc.ssp") as system:
        result = simulate(system, parameter_set="paper", stop_time=10.0)
    write_csv(result, "run.csv")                    # orchestration/ssp/results.py

A run applies the chosen parameter set (reader.SspSystem.parameter_values), then the
caller's overrides.

Stepping (Jacobi, fixed communication step h, t_k = start + k h):
  instantiate, setupExperiment, parameter set, overrides; enterInitializationMode; exchange
  once per component (so values can travel along a chain of components in initialization
  mode); exitInitializationMode; exchange; record row 0 (time t_0);
  for k = 0 .. n-1: every component does doStep(t_k, h); exchange; record row k+1 (t_{k+1}).
An exchange reads the outputs of every component (one get call per component and type), then
sets every connected input (one set call per component and type). Each row is labelled with
the time its values belong to: the outputs after the step that ended at that time and the
inputs as set for the step that starts there. The order in which components step within one
communication step does not affect the results. Multi-rate step hints (osp:StepSizeHint other
than the step) raise SspUnsupported.

The steps run in C (orchestration/ssp/stepper.c, built by orchestration/build.py) when a build
of its current source is there and the run is not instrumented, in Python otherwise: the same
FMI calls with the same arguments in the same order, hence the same results bit for bit. Through
ctypes each FMI call costs the Python loop one to three microseconds, more than most calls of a
native FMU take; the C loop brings the master to the native FMUs' own speed.

Before anything is instantiated, plan_run() checks the request: the times (a step that fits
the run a whole number of times), the size of the results table (at most MAX_RESULT_BYTES in
memory: a run of 1e9 s is refused, not attempted), and every override (typed by its FMU
variable, reader.typed_value; a parameter, or an input that no connection feeds).

Stopping: the loop tests orchestration.interrupt.STOP once per communication step (the C loop
once per chunk of steps of about CHUNK_S) and ends the run with Interrupted when a signal asked
for it (never inside an FMU's code). simulate() turns
SIGINT, SIGTERM and SIGHUP into such requests while it runs, unless its caller does already.

Instrumentation: simulate(..., instrument=f) runs every FMI function of the stepping loop as
f(component name, FMI function name, function) returns it (e.g. timed; the benchmark does).
"""
from __future__ import annotations

import ctypes
import math
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2Integer, fmi2Real, fmi2True, fmi2Warning,
                       fmi2ValueReference)
from fmpy.fmi2 import calloc, free
from fmpy.logging import addLoggerProxy

from orchestration import interrupt
from orchestration.errors import SspError, SspSimulationError, SspUnsupported
from orchestration.ssp import stepper
from orchestration.ssp.format import DEFAULT_SSD
from orchestration.ssp.reader import Component, SspSystem, typed_value

# Types the master exchanges and records, with their ctypes and numpy types.
EXCHANGED_TYPES = {"Real": (fmi2Real, np.float64), "Integer": (fmi2Integer, np.int32),
                   "Boolean": (fmi2Boolean, np.bool_)}
PROGRESS_INTERVAL_S = 1.0
# The C loop runs chunks of steps of about CHUNK_S wall time (a stop request waits for the
# chunk to end), of at most MAX_CHUNK steps.
CHUNK_S = 0.02
MAX_CHUNK = 1 << 16
# The results table a run may hold in memory (rows x columns x 8 bytes).
MAX_RESULT_BYTES = 1 << 30
# instrument(component name, FMI function name, function) -> the function the loop calls.
Instrument = Callable[[str, str, Callable], Callable]


@dataclass(frozen=True)
class RunPlan:
    """A checked run request: its times, the values to set (the parameter set's, then the
    overrides, typed) and the size of its results table."""

    start: float
    stop: float
    step: float
    n_steps: int
    rows: int
    columns: int
    values: dict


def plan_run(system: SspSystem, parameter_set: str | None = None,
             parameters: dict | None = None, start_time: float | None = None,
             stop_time: float | None = None, step_size: float | None = None,
             output_interval: int = 1, record_inputs: bool = False) -> RunPlan:
    """Check a run of `system` (arguments as simulate()) before anything is instantiated;
    SspError names the first problem."""
    start = system.start_time if start_time is None else float(start_time)
    stop = system.stop_time if stop_time is None else stop_time
    step = system.step_size if step_size is None else step_size
    if stop is None:
        raise SspError("no stop time: the SSD's DefaultExperiment has none, give stop_time")
    if step is None:
        raise SspError("no communication step: the SSD has no osp:FixedStepAlgorithm "
                       "annotation, give step_size")
    stop, step = float(stop), float(step)
    if not (math.isfinite(step) and step > 0):
        raise SspError(f"step size {step!r} refused: it must be a finite number > 0")
    if not (math.isfinite(stop) and stop > start):
        raise SspError(f"stop time {stop!r} refused: it must be after the start time {start!r}")
    if step > stop - start:
        raise SspError(f"step {step:g} s is longer than the run ({stop - start:g} s from "
                       f"{start:g} s)")
    if not (isinstance(output_interval, int) and output_interval >= 1):
        raise SspError(f"output_interval {output_interval!r} refused: it must be an "
                       "integer >= 1")
    columns = 1 + sum(1 for c in system.components.values() for v in c.variables.values()
                      if v.type in EXCHANGED_TYPES and (v.causality == "output" or record_inputs
                      and f"{c.name}.{v.name}" in system.fed_inputs))
    steps = (stop - start) / step
    if not math.isfinite(steps):
        raise SspError(f"the run from {start:g} s to {stop:g} s in steps of {step:g} s has "
                       "more steps than a float can count: shorten the run or lengthen the "
                       "step")
    rows = steps / output_interval + 2
    if rows * columns * 8 > MAX_RESULT_BYTES:
        raise SspError(f"the run from {start:g} s to {stop:g} s in steps of {step:g} s has "
                       f"{steps:.3g} steps: its results ({rows:.3g} rows x {columns} columns) "
                       f"would need {_bytes(rows * columns * 8)} of memory, more than the "
                       f"{_bytes(MAX_RESULT_BYTES)} a run may hold: shorten the run or "
                       "lengthen the step")
    n_steps = round(steps)
    if n_steps < 1 or abs(start + n_steps * step - stop) > 1e-9 * max(1.0, abs(stop)):
        raise SspError(f"stop time {stop!r} is not a whole number of steps of {step!r} "
                       f"after {start!r}")
    for component in system.components.values():
        hint = component.step_size_hint
        if hint is not None and not math.isclose(hint, step, rel_tol=1e-12):
            raise SspUnsupported(f"component '{component.name}': osp:StepSizeHint {hint} "
                                 f"differs from the step {step} (multi-rate stepping is not "
                                 "supported)")
    values = system.parameter_values(parameter_set)
    for key, value in (parameters or {}).items():
        values[key] = check_override(system, key, value)
    n_rows = n_steps // output_interval + 1 + (1 if n_steps % output_interval else 0)
    return RunPlan(start, stop, step, n_steps, n_rows, columns, values)


def check_override(system: SspSystem, key: str, value):
    """`value` typed for the variable 'component.variable' of `key`, which must be a
    parameter or an input that no connection feeds; SspError otherwise."""
    component, variable = system.resolve(key, "parameter override")
    if variable.causality not in ("parameter", "input") or variable.variability == "constant":
        raise SspError(f"parameter override '{key}': not a parameter or input "
                       f"(causality {variable.causality})")
    source = system.fed_inputs.get(key)
    if source is not None:
        raise SspError(f"parameter override '{key}': the input is fed by {source}, which "
                       "overwrites it at every step: set a parameter instead")
    return typed_value(variable, value, key)


def simulate(system: SspSystem, parameter_set: str | None = None,
             parameters: dict | None = None, start_time: float | None = None,
             stop_time: float | None = None, step_size: float | None = None,
             output_interval: int = 1, record_inputs: bool = False,
             progress: bool | None = None, instrument: Instrument | None = None) -> np.ndarray:
    """Run `system`; returns a structured array with a 'time' field and one
    'component.variable' field per output (and per input with record_inputs), one row every
    output_interval steps plus the last. Start, stop and step default to the system's
    DefaultExperiment; parameters: 'component.variable' -> value (text or a Python value,
    typed by the variable); progress=None: a progress line on stderr when it is a terminal;
    instrument: see the module docstring."""
    plan = plan_run(system, parameter_set, parameters, start_time, stop_time, step_size,
                    output_interval, record_inputs)
    run = _Run(system, plan.start, plan.step, plan.n_steps, output_interval, record_inputs,
               sys.stderr.isatty() if progress is None else progress, instrument)
    with interrupt.stop_on_signals():
        return run.execute(plan.values)


def _bytes(n: float) -> str:
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


class _Run:
    """One simulation: instances, exchange buffers, result table."""

    def __init__(self, system: SspSystem, start: float, step: float, n_steps: int,
                 output_interval: int, record_inputs: bool, progress: bool,
                 instrument: Instrument | None):
        self.system, self.start, self.step, self.n_steps = system, start, step, n_steps
        self.output_interval, self.progress = output_interval, progress
        self.instrument = instrument
        self._line_open = False     # a progress line without its newline yet
        self.components = list(system.components.values())
        # The latest warnings and errors each instance logged (for the error message).
        self.messages: dict[str, deque] = {}
        self._callbacks = self._make_callbacks()
        self._layout(record_inputs)

    # -- FMU log messages --------------------------------------------------------------------
    def _make_callbacks(self):
        def logger(component, instance_name, status, category, message):
            name = instance_name.decode(errors="replace") if instance_name else "?"
            text = message.decode(errors="replace") if message else ""
            if status >= 1:
                self.messages.setdefault(name, deque(maxlen=10)).append((status, text))
            if status in (1, 2):  # warning, discard: worth seeing, does not stop the run
                print(f"[ssp] {name}: {['', 'warning', 'discard'][status]}: {text}",
                      file=sys.stderr)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))  # formats the variadic FMI log message
        return callbacks

    def _failure(self, component: Component, action: str, error: Exception) -> SspSimulationError:
        # The FMU's own words, each error it logged once, in order (its message is the
        # explanation; the status alone says nothing).
        errors = [text for status, text in self.messages.get(component.name, []) if status >= 3]
        detail = "; ".join(dict.fromkeys(errors)) if errors else str(error)
        return SspSimulationError(f"component '{component.name}' ({component.model_name}) "
                                  f"failed {action}: {' '.join(detail.split())}")

    # -- buffers -----------------------------------------------------------------------------
    def _layout(self, record_inputs: bool) -> None:
        """Per type, all components' outputs live in one ctypes array (each component reads
        into its slice with one call); connected inputs likewise; routing is index arrays."""
        self.outputs = {t: [] for t in EXCHANGED_TYPES}     # type -> [(component, variable)]
        for component in self.components:
            for variable in component.variables.values():
                if variable.causality == "output" and variable.type in EXCHANGED_TYPES:
                    self.outputs[variable.type].append((component, variable))
        position = {t: {(c.name, v.name): i for i, (c, v) in enumerate(entries)}
                    for t, entries in self.outputs.items()}
        self.inputs = {t: [] for t in EXCHANGED_TYPES}      # type -> [(component, variable)]
        routes = {t: [] for t in EXCHANGED_TYPES}           # type -> source index per input
        self.transformed = []                               # (input index, factor, offset)
        for connection in sorted(self.system.connections,
                                 key=lambda c: [x.name for x in self.components].index(
                                     c.end_component)):
            target = self.system.components[connection.end_component]
            variable = target.variables[connection.end_connector]
            kind = variable.type
            self.inputs[kind].append((target, variable))
            routes[kind].append(position[kind][(connection.start_component,
                                                connection.start_connector)])
            if connection.factor is not None:
                self.transformed.append((len(self.inputs[kind]) - 1, connection.factor,
                                         connection.offset))
        self.routes = {t: np.array(r, dtype=np.intp) for t, r in routes.items()}
        self.out_buffers, self.out_views, self.out_calls = self._buffers(self.outputs)
        self.in_buffers, self.in_views, self.in_calls = self._buffers(self.inputs)
        self.route_views = [(self.in_views[kind], self.out_views[kind], route)
                            for kind, route in self.routes.items() if len(route)]
        connected = {(c.name, v.name): i for entries in self.inputs.values()
                     for i, (c, v) in enumerate(entries)}
        columns = [("time", np.float64, None)]
        for component in self.components:
            for variable in component.variables.values():
                if variable.type not in EXCHANGED_TYPES:
                    continue
                if variable.causality == "output":
                    source = ("out", variable.type, position[variable.type][
                        (component.name, variable.name)])
                elif record_inputs and (component.name, variable.name) in connected:
                    source = ("in", variable.type, connected[(component.name, variable.name)])
                else:
                    continue
                columns.append((f"{component.name}.{variable.name}",
                                EXCHANGED_TYPES[variable.type][1], source))
        self.columns = columns
        # Per buffer: which table columns take which buffer entries when a row is recorded.
        self.gather = []
        for side, views in (("out", self.out_views), ("in", self.in_views)):
            for kind in EXCHANGED_TYPES:
                picked = [(i, s[2]) for i, (_, _, s) in enumerate(columns)
                          if s and s[0] == side and s[1] == kind]
                if picked:
                    self.gather.append((views[kind], _index([c for c, _ in picked]),
                                        _index([e for _, e in picked])))

    @staticmethod
    def _buffers(entries_by_type):
        buffers, views, calls = {}, {}, []
        for kind, entries in entries_by_type.items():
            ctype = EXCHANGED_TYPES[kind][0]
            buffer = (ctype * max(1, len(entries)))()
            buffers[kind] = buffer
            views[kind] = np.ctypeslib.as_array(buffer)[:len(entries)]
            start = 0
            while start < len(entries):
                component = entries[start][0]
                end = start
                while end < len(entries) and entries[end][0] is component:
                    end += 1
                count = end - start
                references = (fmi2ValueReference * count)(
                    *[v.value_reference for _, v in entries[start:end]])
                window = (ctype * count).from_buffer(buffer, start * ctypes.sizeof(ctype))
                calls.append((component, kind, references, count, window))
                start = end
        return buffers, views, calls

    # -- the run -----------------------------------------------------------------------------
    def execute(self, values: dict[str, object]) -> np.ndarray:
        self.fmus: dict[str, FMU2Slave] = {}
        n_rows = self.n_steps // self.output_interval + 1 + \
            (1 if self.n_steps % self.output_interval else 0)
        table = np.zeros((n_rows, len(self.columns)), dtype=np.float64)
        initialized = []
        try:
            for component in self.components:
                interrupt.check()
                self.fmus[component.name] = self._instantiate(component)
            self._apply(values)
            for component in self.components:
                self._call(component, "entering initialization mode",
                           self.fmus[component.name].enterInitializationMode)
            self._bind_calls()
            for _ in self.components:
                self._exchange("during initialization")
            for component in self.components:
                self._call(component, "exiting initialization mode",
                           self.fmus[component.name].exitInitializationMode)
                initialized.append(component)
            self._exchange(self.start)
            self._record(table, 0, self.start)
            started = time.monotonic()
            if self.instrument is None and stepper.library() is not None:
                self._step_in_c(table, started)
            else:
                self._step_in_python(table, started)
            if self.progress:
                self._show_progress(self.start + self.n_steps * self.step,
                                    time.monotonic() - started, end="\n")
        finally:
            if self._line_open:
                print(file=sys.stderr, flush=True)
                self._line_open = False
            self._free(initialized)
        return self._to_structured(table)

    def _step_in_python(self, table: np.ndarray, started: float) -> None:
        """The stepping loop (module docstring) in Python: the readable form, and the one an
        instrumented run takes. stepper.c is the same loop, call for call."""
        row, shown = 1, started
        # Locals: this loop runs once per communication step.
        start, step, n_steps, interval = self.start, self.step, self.n_steps, \
            self.output_interval
        step_calls, exchange, record = self.step_calls, self._exchange, self._record
        stop = interrupt.STOP
        for k in range(n_steps):
            if stop.signal:
                raise interrupt.Interrupted(stop.signal)
            t = start + k * step
            for component, do_step, handle in step_calls:
                status = do_step(handle, t, step, fmi2True)
                if status > fmi2Warning:
                    raise self._step_failure(component, t, status)
            t_next = start + (k + 1) * step
            exchange(t_next)
            if (k + 1) % interval == 0 or k + 1 == n_steps:
                record(table, row, t_next)
                row += 1
            if self.progress and time.monotonic() - shown >= PROGRESS_INTERVAL_S:
                shown = time.monotonic()
                self._show_progress(t_next, shown - started)

    def _step_in_c(self, table: np.ndarray, started: float) -> None:
        """The stepping loop in C (orchestration/ssp/stepper.c), in chunks of about CHUNK_S
        between which it tests for a stop request and shows progress."""
        loop = self._c_loop(table)
        steps = stepper.library().auvms_steps
        row, failure = ctypes.c_longlong(1), stepper.Failure()
        k, chunk, shown = 0, 1, started
        stop = interrupt.STOP
        while k < self.n_steps:
            if stop.signal:
                raise interrupt.Interrupted(stop.signal)
            end = min(self.n_steps, k + chunk)
            began = time.monotonic()
            if not steps(ctypes.byref(loop), self.start, self.step, k, end, self.n_steps,
                         self.output_interval, ctypes.byref(row), ctypes.byref(failure)):
                raise self._c_failure(failure)
            now, k = time.monotonic(), end
            if now - began < CHUNK_S / 2:
                chunk = min(2 * chunk, MAX_CHUNK)
            elif now - began > CHUNK_S:
                chunk = max(1, chunk // 2)
            if self.progress and now - shown >= PROGRESS_INTERVAL_S:
                shown = now
                self._show_progress(self.start + k * self.step, now - started)

    def _c_loop(self, table: np.ndarray) -> stepper.Loop:
        """stepper.c's Loop for this run: the bound FMI functions, the addresses of their
        buffers' entries that each route, transformation and recorded column takes, and
        `table`."""
        def entry(buffers, kind, index):
            return ctypes.addressof(buffers[kind]) + index * ctypes.sizeof(buffers[kind]._type_)

        routes = [(entry(self.in_buffers, kind, index), entry(self.out_buffers, kind, int(source)),
                   ctypes.sizeof(self.in_buffers[kind]._type_))
                  for kind, route in self.routes.items() for index, source in enumerate(route)]
        transforms = [(entry(self.in_buffers, "Real", index),
                       entry(self.out_buffers, "Real", int(self.routes["Real"][index])),
                       float(factor), float(offset))
                      for index, factor, offset in self.transformed]
        sides = {"out": self.out_buffers, "in": self.in_buffers}
        recorded = [(entry(sides[side], kind, index), kind == "Real")
                    for _, _, (side, kind, index) in self.columns[1:]]
        transfers = [[(function, handle, references, count, window)
                      for _, _, function, handle, references, count, window in calls]
                     for calls in (self.get_calls, self.set_calls)]
        return stepper.make_loop([(do_step, handle) for _, do_step, handle in self.step_calls],
                                 *transfers, routes, transforms, recorded, table)

    def _c_failure(self, failure: stepper.Failure) -> SspSimulationError:
        """The error the Python loop raises for the call that failed in stepper.c."""
        k, status = failure.k, failure.status
        if failure.where == stepper.FAILED_STEP:
            return self._step_failure(self.step_calls[failure.index][0],
                                      self.start + k * self.step, status)
        calls = self.get_calls if failure.where == stepper.FAILED_GET else self.set_calls
        component, name = calls[failure.index][:2]
        return self._transfer_failure(component, name, status, self.start + (k + 1) * self.step)

    def _step_failure(self, component: Component, t: float, status: int) -> SspSimulationError:
        return self._failure(component, f"in the step from t = {t!r} s",
                             FMICallException("fmi2DoStep", status))

    def _transfer_failure(self, component: Component, name: str, status: int,
                          when: str | float) -> SspSimulationError:
        """A failed fmi2Get<Type> (reading outputs) or fmi2Set<Type> (setting inputs)."""
        action = "reading outputs" if name.startswith("fmi2Get") else "setting inputs"
        return self._failure(component, f"{action} {_moment(when)}",
                             FMICallException(name, status))

    def _call(self, component: Component, action: str, function, *args):
        try:
            return function(*args)
        except FMICallException as error:
            raise self._failure(component, action, error) from None

    def _instantiate(self, component: Component) -> FMU2Slave:
        try:
            fmu = _load_library(component)
        except Exception as error:  # ctypes' OSError, or FMPy's Exception, naming the file
            reason = " ".join(str(error).split())
            raise SspSimulationError(f"component '{component.name}' ({component.source}): "
                                     f"cannot load {component.library.as_posix()}: {reason}"
                                     ) from None
        try:
            fmu.instantiate(callbacks=self._callbacks)
        except Exception as error:  # FMPy raises plain Exception when instantiation fails
            raise self._failure(component, "to instantiate", error) from None
        self._call(component, "in setupExperiment", fmu.setupExperiment,
                   None, self.start, self.start + self.n_steps * self.step)
        return fmu

    def _apply(self, values: dict[str, object]) -> None:
        """Set parameter values: one call per component and type."""
        grouped: dict[tuple[str, str], list[tuple[int, object]]] = {}
        for key, value in values.items():
            component, variable = self.system.resolve(key, "parameter")
            grouped.setdefault((component.name, variable.type), []).append(
                (variable.value_reference, value))
        setters = {"Real": ("setReal", float), "Integer": ("setInteger", int),
                   "Boolean": ("setBoolean", bool), "String": ("setString", str)}
        for (name, kind), items in grouped.items():
            setter, convert = setters[kind]
            try:
                converted = [convert(v) for _, v in items]
            except (TypeError, ValueError):
                raise SspError(f"component '{name}': a {kind} parameter got a value that is not "
                               f"a {kind}: {[v for _, v in items]}") from None
            self._call(self.system.components[name], "while setting parameters",
                       getattr(self.fmus[name], setter), [r for r, _ in items], converted)

    def _bind_calls(self) -> None:
        """The FMI functions of the stepping loop, bound once: FMPy's ctypes functions (its
        Python wrappers cost a microsecond per call) with their instance and buffers, each
        through the instrument if there is one."""
        def bound(name, component):
            function = getattr(self.fmus[component.name].dll, name)  # the ctypes function
            return self.instrument(component.name, name, function) if self.instrument \
                else function
        self.step_calls = [(c, bound("fmi2DoStep", c), self.fmus[c.name].component)
                           for c in self.components]
        self.get_calls, self.set_calls = (
            [(c, f"fmi2{verb}{kind}", bound(f"fmi2{verb}{kind}", c),
              self.fmus[c.name].component, references, count, window)
             for c, kind, references, count, window in calls]
            for verb, calls in (("Get", self.out_calls), ("Set", self.in_calls)))

    def _exchange(self, when: str | float) -> None:
        """Read every output, route it, set every connected input; `when` (a time or a
        phrase) only names the moment in an error message."""
        for component, name, function, handle, references, count, window in self.get_calls:
            status = function(handle, references, count, window)
            if status > fmi2Warning:
                raise self._transfer_failure(component, name, status, when)
        for in_view, out_view, route in self.route_views:
            in_view[:] = out_view[route]
        if self.transformed:
            real_in, real_out = self.in_views["Real"], self.out_views["Real"]
            for index, factor, offset in self.transformed:
                real_in[index] = factor * float(real_out[self.routes["Real"][index]]) + offset
        for component, name, function, handle, references, count, window in self.set_calls:
            status = function(handle, references, count, window)
            if status > fmi2Warning:
                raise self._transfer_failure(component, name, status, when)

    def _record(self, table: np.ndarray, row: int, t: float) -> None:
        table[row, 0] = t
        for view, columns, entries in self.gather:
            table[row, columns] = view[entries]

    def _show_progress(self, t: float, elapsed: float, end: str = "") -> None:
        total = self.n_steps * self.step
        done = t - self.start
        rate = f", {done / elapsed:.2f}x real time" if elapsed > 0 else ""
        print(f"\r[ssp] {self.system.name}: t = {t:.2f} s of {self.start + total:.2f} s "
              f"({100 * done / total:.0f} %){rate}", end=end, file=sys.stderr, flush=True)
        self._line_open = not end

    def _free(self, initialized: list[Component]) -> None:
        for component in initialized:
            try:
                self.fmus[component.name].terminate()
            except FMICallException:
                pass  # the run already failed or ends here; freeing below still matters
        for fmu in self.fmus.values():
            fmu.freeInstance()

    def _to_structured(self, table: np.ndarray) -> np.ndarray:
        result = np.empty(len(table), dtype=[(name, dtype) for name, dtype, _ in self.columns])
        for index, (name, dtype, _) in enumerate(self.columns):
            result[name] = table[:, index].astype(dtype)
        return result


# FMPy loads a library from inside its binaries folder: os.chdir there and back, which is
# process-wide. Two threads loading at once (Dask threads share a process) can leave the
# process in one FMU's unzip folder, which is deleted with its run.
_LIBRARY_LOAD = threading.Lock()


def _load_library(component: Component) -> FMU2Slave:
    description = component.model_description
    with _LIBRARY_LOAD:
        working_dir = os.getcwd()
        try:
            return FMU2Slave(guid=description.guid, unzipDirectory=str(component.unzip_dir),
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             instanceName=component.name)
        finally:
            os.chdir(working_dir)   # FMPy 0.3 leaves it in the binaries' folder on failure


def _index(positions: list[int]) -> slice | np.ndarray:
    """A slice where the positions are consecutive (numpy copies a slice several times faster
    than it gathers an index array), the index array otherwise."""
    if positions == list(range(positions[0], positions[0] + len(positions))):
        return slice(positions[0], positions[0] + len(positions))
    return np.array(positions)


def _moment(when: str | float) -> str:
    return when if isinstance(when, str) else f"at t = {when!r} s"


def simulate_ssp(path: str | Path, ssd_name: str = DEFAULT_SSD, **options) -> np.ndarray:
    """Read `path` (.ssp or folder) and run it once; options as simulate()."""
    with SspSystem(path, ssd_name) as system:
        return simulate(system, **options)
