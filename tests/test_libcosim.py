"""The same .ssp archives run in libcosim (libcosimpy) and in our master give the same results.

libcosimpy applies the parameter sets a system description binds first, so a set is chosen by
.ssd: SystemStructure.ssd binds the paper set, <set>.ssd each set alone.

Stated tolerance: the end-effector and vehicle positions after 20 s agree within 1e-6 m (and
angles within 1e-6 rad). The two engines exchange the same values at
the same communication points, but the plant's arithmetic is not reproducible to the
last bit across the two hosts (1-ulp differences seen after a few steps), and a closed loop
amplifies them slightly; positions are compared, not every last digit.
"""
import zipfile

import pytest

from auvmslib.interface import DEFAULT_PARAMETER_SET, PAPER_PARAMETER_SETS
from native_systems import libcosim_values
from orchestration.paths import ssp_path
from orchestration.ssp.master import simulate
from orchestration.ssp.reader import SspSystem

STOP_TIME = 20.0
STEPS = 2000
COMPARED = ("plant.ee_x", "plant.ee_y", "plant.x", "plant.y", "plant.psi", "plant.q1",
            "plant.q2")
TOLERANCE = 1e-6



@pytest.mark.parametrize("ssd, parameter_set", [
    ("SystemStructure.ssd", DEFAULT_PARAMETER_SET),
    *((f"{name}.ssd", name) for name in PAPER_PARAMETER_SETS)])  # the others: values only
@pytest.mark.parametrize("controller", ["rsiflc", "cflc", "smc", "pid"])
def test_libcosim_and_our_master_agree_on_a_20_s_run(tmp_path, controller, ssd, parameter_set):
    folder = tmp_path / controller
    with zipfile.ZipFile(ssp_path(controller)) as archive:
        archive.extractall(folder)
    theirs = libcosim_values(folder, ssd, STEPS)
    with SspSystem(folder, ssd) as system:
        assert system.parameter_set_names == [parameter_set]
        ours = simulate(system, stop_time=STOP_TIME, progress=False)[-1]
    for name in COMPARED:
        assert abs(ours[name] - theirs[name]) < TOLERANCE, (name, ours[name], theirs[name])
