"""The tuned PID as a system of its own, and the presets of the robustness studies that test
the paper's claims (Monte Carlo over random model errors, the lags, the gains with the tuned
PID)."""
from __future__ import annotations

import numpy as np
import pytest

from auvmslib.closed_loop import simulate as simulate_in_process
from auvmslib.interface import CONFIGURATIONS, PARAMETER_SETS, PID_TUNED, label
from auvmslib.tuning import pole_placement_pid, tuned_pid_gains
from orchestration import cli, sweep
from orchestration.claims import STUDIES
from orchestration.conditions import HARD_SPREADS, random_model_overrides
from orchestration.in_process import closed_loop_objects
from orchestration.paths import ssp_path
from orchestration.runs import simulate_system
from orchestration.ssp.format import ssd_for_parameter_set
from orchestration.ssp.reader import SspSystem

TUNED = dict(CONFIGURATIONS[PID_TUNED].parameters)


def test_the_tuned_pid_is_the_pid_fmu_with_its_gains_in_every_parameter_set():
    assert CONFIGURATIONS[PID_TUNED].controller is CONFIGURATIONS["pid"].controller
    assert label(PID_TUNED) == "PID (tuned)" and TUNED == tuned_pid_gains()
    for name in PARAMETER_SETS:
        with SspSystem(*_binding(PID_TUNED, name)) as tuned, \
                SspSystem(*_binding("pid", name)) as paper:
            assert tuned.components["controller"].model_name == "PidController"
            values = tuned.parameter_values(name)
            assert {k: values[f"controller.{k}"] for k in TUNED} == TUNED
            assert "controller.KP" not in paper.parameter_values(name)   # the paper's gains
            assert values["controller.model_scale"] == \
                paper.parameter_values(name)["controller.model_scale"]


def _binding(system: str, parameter_set: str) -> tuple:
    """(archive, the description in it that binds `parameter_set`) of a project system."""
    return ssp_path(system), ssd_for_parameter_set(ssp_path(system), parameter_set)


def test_the_tuned_pid_system_runs_what_the_model_library_computes():
    """1 s of auvms_pid_tuned.ssp through our master equals the in-process closed loop with
    the configuration's gains (the paper set), bit for bit."""
    result = simulate_system(ssp_path(PID_TUNED), "paper", {}, stop_time=1.0)
    with SspSystem(ssp_path(PID_TUNED)) as system:
        values = system.parameter_values("paper")
    rows = simulate_in_process(*closed_loop_objects("pid", values), 1.0, 0.01)
    np.testing.assert_array_equal(result["plant.ee_x"], rows["ee"][:, 0])
    np.testing.assert_array_equal(result["controller.fx_task"][1:], rows["task_force"][1:, 0])


def _specs(*args):
    parsed = cli.make_parser().parse_args(["sweep", *args, "--stop-time", "20"])
    return sweep.expand(sweep.define_study(parsed))


def test_the_monte_carlo_preset_gives_every_system_the_drawn_model():
    specs = _specs("--preset", "montecarlo", "-s", "random_model", "-c", "rsiflc", "-c", "smc",
                   "--seeds", "1")
    assert len(specs) == 2 * 20
    for spec in specs:
        seed = int(dict(spec.axes)["model_seed"])
        overrides = dict(spec.overrides)
        overrides.pop("plant.noise_seed")
        assert overrides == random_model_overrides(seed)
    hard = _specs("--preset", "montecarlo-hard", "-c", "cflc", "--seeds", "1")
    assert dict(hard[0].overrides)["controller.m_v"] == \
        random_model_overrides(1, HARD_SPREADS)["controller.m_v"]
    assert len({s.key for s in specs}) == len(specs)


def test_the_lag_presets_set_the_plants_lags_for_every_system():
    specs = _specs("--preset", "t-motor", "-s", "paper_no_noise", "-c", "rsiflc", "-c",
                   PID_TUNED, "--seeds", "1")
    assert [dict(s.overrides)["plant.T_motor"] for s in specs[:8]] == \
        [0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2]
    thruster = _specs("--preset", "t-thruster", "-c", "cflc", "--seeds", "1")
    assert {"plant.T_thruster"} < set(dict(thruster[0].overrides))


def test_the_gain_presets_include_the_tuned_pid():
    def at(specs, axis, value):
        return next(dict(s.overrides) for s in specs
                    if dict(s.axes)[axis] == value and s.system == PID_TUNED)
    kc = _specs("--preset", "kc", "-c", PID_TUNED, "--seeds", "1")
    assert at(kc, "Kc", 5.0)["controller.KP"] == pytest.approx(TUNED["KP"], rel=1e-11)
    assert at(kc, "Kc", 10.0)["controller.KI"] == pytest.approx(2 * TUNED["KI"], rel=1e-11)
    gamma = _specs("--preset", "gamma", "-c", "rsiflc", "-c", PID_TUNED, "--seeds", "1")
    assert at(gamma, "Gamma", 2.0)["controller.KI"] == pytest.approx(TUNED["KI"], rel=1e-11)
    assert at(gamma, "Gamma", 50.0) == {"controller.KI": pytest.approx(25 * TUNED["KI"]),
                                        "plant.noise_seed": 1}   # only the integral gain
    lam = [s for s in _specs("--preset", "lambda", "-c", PID_TUNED, "--seeds", "1")]
    five = at(lam, "Lambda", 5.0)
    placed = pole_placement_pid(TUNED["KI"] / 8.0, 5.0)   # m = KI / pole^3 at pole 2
    assert {k: five[f"controller.{k}"] for k in placed} == pytest.approx(placed, rel=1e-11)
    assert at(lam, "Lambda", 2.0)["controller.KD"] == pytest.approx(TUNED["KD"], rel=1e-11)


def test_the_presets_still_refuse_what_has_no_analogue():
    with pytest.raises(sweep.UsageError, match="no disturbance estimator"):
        _specs("--preset", "gamma", "-c", "pid")
    with pytest.raises(sweep.UsageError, match="no separate error-dynamics slope"):
        _specs("--preset", "lambda", "-c", "cflc")


def test_the_reports_studies_are_valid_commands_of_the_sweep():
    for study in STUDIES.values():
        words = study.command().split()[2:]
        assert words[0] == "sweep" and f"-n {study.name}" in study.command()
        parsed = cli.make_parser().parse_args(words)
        defined = sweep.define_study(parsed)
        assert defined.name == study.name and defined.scenario == study.scenario
        assert list(defined.systems) == list(study.systems) and defined.seeds == (1,)
