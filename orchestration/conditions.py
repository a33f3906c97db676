"""The conditions the paper's claims are judged in, and the seeded draws that go with them.

A condition is a parameter set of the SSP systems (auvmslib.interface.PARAMETER_SETS,
ssp/parameter_sets/<component>.<set>.ssv). `paper` and `nominal` are written by hand; the
others derive from them by a few changes, and this module writes their files
(`python -m orchestration.conditions`; tests/test_conditions.py checks that they are
current):

  paper_no_noise         the paper's current, disturbance and 80 % model, no sensor noise
  paper_zero_mean_noise  the paper's condition with the position noise's mean set to 0
  random_model           as paper_no_noise, but the controllers' model has every coefficient
                         off by its own random factor (model seed 1; below), not 80 %
  initial_error          as paper_no_noise, the end effector starting 0.05 m from the path in
                         x and in y (the arm in its rest pose, the vehicle moved)

The random model (docs/parameters.md, "Random model errors"): each coefficient c of the
controllers' nominal model becomes f c with f = spread^U, U uniform on [-1, 1) (log-uniform
on [1/spread, spread]), drawn from its own stream, numpy's PCG64 seeded by
SeedSequence([model_seed, crc32(name)]): the same seed gives the same model, and adding,
removing or reordering coefficients changes no other coefficient's factor. The draw is made
here, in the orchestration, and given to the controller as parameter values
(controller.<name>, model_scale 1), so that it works for any controller FMU with the
contract's nominal-model parameters (Python or native) and the drawn model is explicit data.
Kinematics (l1, l2, base_x, base_y) stays exact: an error there is a calibration error that
no feedback removes; rho (redundant with Ca, Cd) and the actuator limits are not model
coefficients.

The scenario options on top of any condition: an initial end-effector error
(initial_error_values) and random initial estimates of the RSIFLC's disturbance estimator
(random_initial_estimates, the paper's "random values ... assigned to the estimated system
disturbance vectors", Section V-B).
"""
from __future__ import annotations

import argparse
import math
import sys
import textwrap
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from lxml import etree

from auvmslib.interface import (CONTROLLER_COMPONENT, INITIAL_ERROR, NOMINAL_SCENARIO,
                                PAPER_NO_NOISE, PAPER_SCENARIO, PAPER_ZERO_MEAN_NOISE,
                                PARAMETER_SETS, PLANT_COMPONENT, RANDOM_MODEL)
from auvmslib.parameters import PlantParameters

from orchestration.paths import PARAMETER_SET_DIR
from orchestration.ssp.format import NS


@dataclass(frozen=True)
class Condition:
    """A parameter set as the report presents it: a short tag, a title, what its plant and
    controller sets hold, and what it tests."""

    name: str
    tag: str
    title: str
    plant: str
    controller: str
    purpose: str
    stop_time: float | None = None   # s; None: the system's default experiment (180 s)


CONDITIONS: dict[str, Condition] = {c.name: c for c in (
    Condition(PAPER_SCENARIO, "(a)", "the paper's uncertain condition",
              "current (0.2, 0.1) m/s, disturbance [10 N, 5 N, 0.5, 0.2, 0.1 N.m], noise on "
              "x_m, y_m mean 0.01 m std 0.01 m, psi_m std 0.2 deg",
              "80 % model", "Table IV and Figs. 9-14 as the paper states the condition"),
    Condition(PAPER_NO_NOISE, "(b)", "the paper's uncertainties without sensor noise",
              "current and disturbance as (a), no sensor noise", "80 % model",
              "whether the paper's magnitudes and ranking are those of a noise-free run"),
    Condition(PAPER_ZERO_MEAN_NOISE, "(c)", "sensor noise without the bias",
              "as (a), position noise mean 0 (std 0.01 m)", "80 % model",
              "what the bias of (a) does: the noise alone, without the floor it sets"),
    Condition(NOMINAL_SCENARIO, "(d)", "nominal", "no current, disturbance or noise",
              "exact model", "what the controllers do without any uncertainty"),
    Condition(INITIAL_ERROR, "(e)", "initial end-effector error, no noise",
              "as (b), end effector 0.05 m from the path in x and y at t = 0", "80 % model",
              "the convergence statements of Figs. 9, 10 and 13 (30 s: the path's first "
              "segment)", stop_time=30.0),
    Condition(RANDOM_MODEL, "(f)", "random model errors (model seed 1)",
              "as (b)", "every coefficient off by its own factor (x/ 1.3; geometry x/ 1.05)",
              "robustness to a model that is wrong in every coefficient, not by one scale"),
)}
# What `python orchestration/run.py` runs: the conditions the claims table needs. The random
# model is judged over many seeds by the Monte Carlo study (sweep --preset montecarlo).
DEFAULT_CONDITIONS = (PAPER_SCENARIO, PAPER_NO_NOISE, PAPER_ZERO_MEAN_NOISE, NOMINAL_SCENARIO,
                      INITIAL_ERROR)


def condition(name: str) -> Condition:
    """The condition of a parameter set (a user's set gets a plain entry)."""
    return CONDITIONS.get(name) or Condition(name, "", name, "its parameter set", "", "")


def short_name(name: str) -> str:
    """A condition's tag, "(a)" ..., or a user's set's name."""
    return condition(name).tag or name


# -- random model errors ---------------------------------------------------------------------
@dataclass(frozen=True)
class CoefficientClass:
    """Coefficients of the nominal model that share a spread (factor range x/ spread)."""

    name: str
    parameters: tuple[str, ...]
    spread: float


RANDOM_MODEL_CLASSES = (
    CoefficientClass("rigid inertia", ("m_v", "Iz_v", "m1", "m2"), 1.3),
    CoefficientClass("added mass", ("X_udot", "Y_vdot", "N_rdot", "Ca1", "Ca2"), 1.3),
    CoefficientClass("damping", ("X_u", "Y_v", "N_r", "X_uu", "Y_vv", "N_rr", "Cd1", "Cd2"),
                     1.3),
    CoefficientClass("dynamic geometry", ("r1", "r2", "thruster_x", "thruster_y"), 1.05),
)
# Left exact: kinematics (calibration, not dynamics), rho (redundant with Ca, Cd), limits.
EXACT_MODEL_PARAMETERS = ("rho", "base_x", "base_y", "l1", "l2", "thrust_max", "torque_max")
# The "hard" level of the Monte Carlo study: the dynamic classes at x/ 2.
HARD_SPREADS = {"rigid inertia": 2.0, "added mass": 2.0, "damping": 2.0}
RANDOM_MODEL_SEED = 1  # the draw the random_model parameter set holds


def seeded_uniform(seed: int, name: str) -> float:
    """U uniform on [-1, 1): the first double of the stream of (seed, name), numpy's PCG64
    seeded by SeedSequence([seed, crc32(name)]) (module doc)."""
    if isinstance(seed, bool) or not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"a seed is a whole number >= 0, not {seed!r}")
    stream = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        [seed, zlib.crc32(name.encode())])))
    return 2.0 * float(stream.random()) - 1.0


def model_factor(model_seed: int, name: str, spread: float) -> float:
    """spread^U, U = seeded_uniform(model_seed, name): log-uniform on [1/spread, spread)."""
    if not (math.isfinite(spread) and spread >= 1):
        raise ValueError(f"the spread of a model factor must be a number >= 1, not {spread!r}")
    return float(spread ** seeded_uniform(model_seed, name))


def random_model(model_seed: int, spreads: Mapping[str, float] | None = None,
                 truth: PlantParameters = PlantParameters()) -> dict[str, float]:
    """The drawn nominal model: {coefficient: factor x its value in `truth`} for every
    coefficient of RANDOM_MODEL_CLASSES; `spreads` replaces classes' spreads by name."""
    spreads = dict(spreads or {})
    unknown = set(spreads) - {c.name for c in RANDOM_MODEL_CLASSES}
    if unknown:
        raise ValueError(f"no coefficient class {sorted(unknown)} (classes: "
                         f"{', '.join(c.name for c in RANDOM_MODEL_CLASSES)})")
    return {name: model_factor(model_seed, name, spreads.get(cls.name, cls.spread))
            * getattr(truth, name)
            for cls in RANDOM_MODEL_CLASSES for name in cls.parameters}


def random_model_overrides(model_seed: int, spreads: Mapping[str, float] | None = None,
                           truth: PlantParameters = PlantParameters()) -> dict[str, float]:
    """The drawn model as controller parameter values (SSP paths), with model_scale 1 so that
    no uniform scale acts on top."""
    return {f"{CONTROLLER_COMPONENT}.model_scale": 1.0,
            **{f"{CONTROLLER_COMPONENT}.{name}": value
               for name, value in random_model(model_seed, spreads, truth).items()}}


def truth_from_values(values: Mapping[str, object]) -> PlantParameters:
    """The plant's physical parameters from SSP values ('plant.m_v': ..., defaults else)."""
    prefix = PLANT_COMPONENT + "."
    names = {f.name for f in fields(PlantParameters)}
    return PlantParameters(**{k[len(prefix):]: float(v) for k, v in values.items()
                              if k.startswith(prefix) and k[len(prefix):] in names})


# -- scenario options ------------------------------------------------------------------------
# The range of a random initial estimate: about 3x the lumped disturbance the estimator
# converges to on the paper's path (0.24 N RMS, at most 0.38 N); the paper gives none.
ESTIMATE_BOUND = 1.0  # N
ESTIMATE_PARAMETERS = ("upsilon0_x", "upsilon0_y")


def random_initial_estimates(seed: int, bound: float = ESTIMATE_BOUND) -> dict[str, float]:
    """Upsilon(0) of the RSIFLC's estimator, uniform in [-bound, bound) per axis, each from
    its own stream of (seed, parameter name): controller parameter values (SSP paths)."""
    if not (math.isfinite(bound) and bound >= 0):
        raise ValueError(f"the bound of the initial estimates must be a number >= 0 N, not "
                         f"{bound!r}")
    return {f"{CONTROLLER_COMPONENT}.{name}": bound * seeded_uniform(seed, name)
            for name in ESTIMATE_PARAMETERS}


def initial_error_values(error_x: float, error_y: float, x0: float, y0: float
                         ) -> dict[str, float]:
    """Plant parameter values (SSP paths) that start the end effector at e(0) = (error_x,
    error_y) from the desired start (e = desired - actual): the vehicle moved by -e from
    (x0, y0), the arm in its pose."""
    for name, value in (("initial error x", error_x), ("initial error y", error_y)):
        if not math.isfinite(value):
            raise ValueError(f"the {name} must be a finite number of metres, not {value!r}")
    return {f"{PLANT_COMPONENT}.x0": x0 - error_x, f"{PLANT_COMPONENT}.y0": y0 - error_y}


INITIAL_ERROR_SIZE = 0.05  # m per axis, the initial_error condition


@dataclass(frozen=True)
class ScenarioOptions:
    """The run options on top of a parameter set: an initial end-effector error (m per
    axis), a random model (its seed; on the controllers' nominal model) and random initial
    estimates (their seed; on the controllers that have the estimator's parameters)."""

    initial_error: tuple[float, float] | None = None
    model_seed: int | None = None
    estimate_seed: int | None = None

    def overrides(self, values: Mapping[str, object], variables) -> dict[str, object]:
        """The parameter values the options give a system whose set (with the user's
        overrides) has `values` and whose parameters are `variables` (SSP paths)."""
        out = {}
        if self.initial_error is not None:
            out.update(initial_error_values(*self.initial_error,
                                            float(values[f"{PLANT_COMPONENT}.x0"]),
                                            float(values[f"{PLANT_COMPONENT}.y0"])))
        if self.model_seed is not None:
            out.update(random_model_overrides(self.model_seed, truth=truth_from_values(values)))
        if self.estimate_seed is not None:
            drawn = random_initial_estimates(self.estimate_seed)
            if set(drawn) <= set(variables):
                out.update(drawn)
        return out

    def describe(self) -> list[str]:
        """One line per option that is set."""
        lines = []
        if self.initial_error is not None:
            lines.append("initial end-effector error e(0) = (%g, %g) m" % self.initial_error)
        if self.model_seed is not None:
            lines.append(f"random model errors, model seed {self.model_seed}")
        if self.estimate_seed is not None:
            lines.append(f"random initial estimates of the RSIFLC's estimator within "
                         f"+-{ESTIMATE_BOUND:g} N, seed {self.estimate_seed}")
        return lines


# -- the derived parameter sets --------------------------------------------------------------
def read_parameter_set(path: Path) -> list[tuple[str, str, str]]:
    """(name, type, value text) of every parameter of an .ssv, in order."""
    root = etree.parse(str(path)).getroot()
    return [(p.get("name"), etree.QName(p[0]).localname, p[0].get("value"))
            for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS)]


def _typed_text(value) -> tuple[str, str]:
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    return "Real", repr(float(value))


def parameter_set_text(name: str, comment: str, parameters) -> str:
    """An .ssv in the layout of ssp/parameter_sets/."""
    wrapped = textwrap.wrap(f"<!-- {comment} -->", 96, subsequent_indent="     ")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', *wrapped,
             f'<ssv:ParameterSet version="1.0" name="{name}"',
             f'    xmlns:ssv="{NS["ssv"]}">', "  <ssv:Parameters>"]
    lines += [f'    <ssv:Parameter name="{n}"><ssv:{kind} value="{text}"/></ssv:Parameter>'
              for n, kind, text in parameters]
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(lines)


def _derived(base, changes: Mapping[str, object]):
    """The base's parameters with `changes` applied (values replaced, new names appended)."""
    changed = {n: _typed_text(v) for n, v in changes.items()}
    out = [(n, *changed.pop(n)) if n in changed else (n, kind, text) for n, kind, text in base]
    return out + [(n, kind, text) for n, (kind, text) in changed.items()]


def derived_parameter_sets(directory: Path = PARAMETER_SET_DIR) -> dict[str, str]:
    """File name -> text of every derived set (module doc), from the paper set in
    `directory`."""
    plant = read_parameter_set(directory / f"{PLANT_COMPONENT}.{PAPER_SCENARIO}.ssv")
    controller = read_parameter_set(directory / f"{CONTROLLER_COMPONENT}.{PAPER_SCENARIO}.ssv")
    start = {n: float(text) for n, _, text in plant if n in ("x0", "y0")}
    no_noise = _derived(plant, {"noise_enabled": False})
    drawn = {p.split(".", 1)[1]: v for p, v in random_model_overrides(RANDOM_MODEL_SEED).items()}
    offsets = {p.split(".", 1)[1]: v for p, v in initial_error_values(
        INITIAL_ERROR_SIZE, INITIAL_ERROR_SIZE, start["x0"], start["y0"]).items()}
    generated = "Generated by orchestration/conditions.py from the paper set; do not edit."
    sets = {
        PAPER_NO_NOISE: (no_noise, controller, "the paper's condition without sensor noise "
                         "(noise_enabled false)"),
        PAPER_ZERO_MEAN_NOISE: (_derived(plant, {"noise_pos_mean": 0.0}), controller,
                                "the paper's condition with zero-mean position noise"),
        RANDOM_MODEL: (no_noise, _derived(controller, drawn),
                       f"plant as {PAPER_NO_NOISE}; the controllers' model drawn with model "
                       f"seed {RANDOM_MODEL_SEED} (every coefficient off by its own factor)"),
        INITIAL_ERROR: (_derived(no_noise, offsets), controller,
                        f"as {PAPER_NO_NOISE}, the end effector starting {INITIAL_ERROR_SIZE} m "
                        "from the path in x and in y (vehicle moved, arm in its pose)"),
    }
    files = {}
    for name, (plant_set, controller_set, what) in sets.items():
        for component, parameters in ((PLANT_COMPONENT, plant_set),
                                      (CONTROLLER_COMPONENT, controller_set)):
            comment = f"{component.capitalize()}, condition '{name}': {what}. {generated}"
            files[f"{component}.{name}.ssv"] = parameter_set_text(name, comment, parameters)
    assert set(sets) | {PAPER_SCENARIO, NOMINAL_SCENARIO} == set(PARAMETER_SETS)
    return files


def write_parameter_sets(directory: Path = PARAMETER_SET_DIR) -> list[Path]:
    written = []
    for name, text in derived_parameter_sets(directory).items():
        path = directory / name
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
            written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write the derived parameter sets of "
                                     "ssp/parameter_sets/ (orchestration/conditions.py)")
    parser.parse_args(argv)
    for path in write_parameter_sets():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
