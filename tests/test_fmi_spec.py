"""docs/fmi-behaviour.md, proven: every case of tests/fmi_spec.py against every built variant
of every FMU (the pythonfmu FMUs in build/fmus/, the native C FMUs in build/fmus/native/), in
two hosts: FMPy's ctypes functions (tests/fmi_spec_runner.py) and a C program
(tests/native/fmi_spec_host.c), so that every refusal is also shown to come back as a status
in a host that is not Python. Each host runs all cases of one FMU in one process, from a
script written here; a crash shows as the cases missing from its output.

SCRIPT FORMAT (one command per line, tokens without spaces; `@null` is a NULL pointer,
`@empty` an empty string or list, lists are comma-separated, numbers as C's strtod reads
them):

    load <unzipped FMU folder> <modelIdentifier>          once, first
    case <id>                       frees the instance of the previous case
    instantiate <name> <fmuType> <guid> <resource URI> <ok|null|nologger> <loggingOn>
    free | handle <null|stale|live>  (the next calls use NULL / the freed / the live handle)
    setupExperiment <toleranceDefined> <tolerance> <startTime> <stopTimeDefined> <stopTime>
    enterInitializationMode | exitInitializationMode | terminate | reset | cancelStep
    get<Real|Integer|Boolean|String> <nvr> <vrs> <buf|@null>
    set<Real|Integer|Boolean|String> <nvr> <vrs> <values>
    doStep <t> <h>                   steps <count> <t0> <h>   (doStep(t0 + k h, h) until not OK)
    get<|Real|Integer|Boolean|String>Status <kind> <buf|@null>
    getFMUstate <slot> | setFMUstate <slot|@null> | freeFMUstate <slot>
    serialize <slot> | deserialize <slot> <hex bytes>
    setDebugLogging <loggingOn> <nCategories> <categories>
    getDirectionalDerivative | setRealInputDerivatives | getRealOutputDerivatives <vr>

Each host prints `case <id>` as a case starts, `log <status> <text>` for every message the
FMU logs, `call <status> [values] seconds=<s>` after each command (fmi2Instantiate: status 0
for an instance, -1 for NULL; steps: the number of steps done) and `done` at the end.
"""
from __future__ import annotations

import functools
import json
import shutil
import signal
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

import fmi_spec
from orchestration.bench import compile_c_host
from fmi_spec import (BUF, CASES, COPY, GUID, INPUT, NULL, OUTPUT, OUTPUTS, RESOURCES, STATE,
                      Call, Case, NATIVE, PYTHONFMU, V)
from fmu_helpers import RecordedFmu
from auvmslib.interface import MODELS
from orchestration.paths import FMU_DIR, PROJECT_ROOT

TESTS = Path(__file__).resolve().parent
HOST_SOURCE = TESTS / "native" / "fmi_spec_host.c"
RUNNER = TESTS / "fmi_spec_runner.py"
BARE_ENVIRONMENT = {"PATH": "/usr/bin:/bin"}
VARIANT_FOLDERS = {PYTHONFMU: FMU_DIR, NATIVE: FMU_DIR / "native"}
HOSTS = ("fmpy", "c")


def variant_fmu(variant: str, model: str) -> Path:
    return VARIANT_FOLDERS[variant] / f"{model}.fmu"


# -- writing a script ------------------------------------------------------------------------
@dataclass
class Fmu:
    """One built FMU, unpacked for the hosts, with what the script writer resolves."""
    variant: str
    model: str
    directory: Path
    copies: Path  # where COPY(...) folders go
    description: object = None
    variables: dict = field(default_factory=dict)

    def __post_init__(self):
        self.description = read_model_description(str(self.directory))
        self.variables = {v.name: v for v in self.description.modelVariables}

    @property
    def identifier(self) -> str:
        return self.description.coSimulation.modelIdentifier

    def first(self, causality: str):
        return next((v for v in self.description.modelVariables
                     if v.causality == causality and v.type == "Real"), None)

    def outputs(self) -> list[int]:
        return [v.valueReference for v in self.description.modelVariables
                if v.causality == "output"]


def skip_reason(fmu: Fmu, case: Case) -> str:
    """Why `case` does not apply to `fmu` ('' if it does)."""
    if fmu.variant not in case.variants:
        return f"the case is for the {', '.join(case.variants)} variant only"
    if case.models is not None and fmu.model not in case.models:
        return f"the case is for {', '.join(case.models)} only"
    if case.requires and case.requires not in fmu.variables:
        return (f"{fmu.model} of this build has no {case.requires} (the bounded work per step "
                "of issue 13 item 2 is not in this build's model library)")
    names = {a.name for c in case.calls for a in _symbols(c.args) if isinstance(a, V)}
    missing = sorted(names - set(fmu.variables))
    if missing:
        return f"{fmu.model} has no variable {', '.join(missing)}"
    if any(a == INPUT for c in case.calls for a in _symbols(c.args)) and \
            fmu.first("input") is None:
        return f"{fmu.model} has no input"
    return ""


def _symbols(args):
    for arg in args:
        if isinstance(arg, tuple):
            yield from _symbols(arg)
        else:
            yield arg


def _reference(fmu: Fmu, item) -> list[int]:
    if isinstance(item, V):
        return [fmu.variables[item.name].valueReference]
    if item == INPUT:
        return [fmu.first("input").valueReference]
    if item == OUTPUT:
        return [fmu.first("output").valueReference]
    if item == OUTPUTS:
        return fmu.outputs()
    return [int(item)]


def _token(value) -> str:
    if value is NULL or value is None:
        return "@null"
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return ",".join(_token(v) for v in value) if value else "@empty"
    text = str(value)
    return text if text else "@empty"


def serialized_state(fmu: Fmu, spec: STATE) -> bytes:
    """The bytes of STATE `spec` for `fmu` (its own state, edited) ."""
    if spec.raw is not None:
        return spec.raw
    data = _own_state(fmu.variant, fmu.model, str(fmu.directory), spec.steps)
    if not spec.edit:
        return data
    state = json.loads(data)
    for path, value in spec.edit:
        target = state
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return json.dumps(state).encode()


@functools.cache
def _own_state(variant: str, model: str, directory: str, steps: int) -> bytes:
    """fmi2SerializeFMUstate of a fresh instance initialized at t = 0 after `steps` steps of
    0.01 s (through FMPy, in this process)."""
    with RecordedFmu(variant_fmu(variant, model), instance_name=f"state-{variant}-{model}",
                     unzip_directory=Path(directory)) as instance:
        instance.initialize()
        for k in range(steps):
            instance.fmu.doStep(k * 0.01, 0.01)
        state = instance.fmu.getFMUstate()
        data = instance.fmu.serializeFMUstate(state)
        instance.fmu.freeFMUstate(state)
    return bytes(data)


def _copy_uri(fmu: Fmu, copy: COPY) -> str:
    target = fmu.copies / copy.folder / "resources"
    if not target.exists():
        source = fmu.directory / "resources"
        if source.is_dir():
            shutil.copytree(source, target)
        else:
            target.mkdir(parents=True)
    return target.as_uri()


def command_line(fmu: Fmu, call: Call) -> str:
    """The script line of `call` for `fmu`."""
    f, args = call.function, list(call.args)
    if f == "instantiate":
        name, fmu_type, guid, uri, callbacks, logging_on = args
        guid = fmu.description.guid if guid == GUID else guid
        uri = ((fmu.directory / "resources").as_uri() if uri == RESOURCES else
               _copy_uri(fmu, uri) if isinstance(uri, COPY) else uri)
        args = [name, fmu_type, guid, uri, callbacks, logging_on]
    elif f[:3] in ("get", "set") and f[3:] in ("Real", "Integer", "Boolean", "String"):
        nvr, references, third = args
        if isinstance(references, tuple):
            references = [vr for item in references for vr in _reference(fmu, item)]
            nvr = len(references)
        args = [nvr, references, "buf" if third is BUF else third]
    elif f.endswith("Status"):
        args = [args[0], "buf" if args[1] is BUF else args[1]]
    elif f in ("getDirectionalDerivative", "setRealInputDerivatives",
               "getRealOutputDerivatives"):
        args = _reference(fmu, args[0])
    elif f == "deserialize":
        args = [args[0], serialized_state(fmu, args[1]).hex()]
    return " ".join([f, *map(_token, args)])


def write_script(fmu: Fmu, path: Path) -> list[Case]:
    """The script of every case that applies to `fmu` into `path`; returns those cases."""
    lines, cases = [f"load {fmu.directory} {fmu.identifier}"], []
    for case in CASES:
        if skip_reason(fmu, case):
            continue
        cases.append(case)
        lines.append(f"case {case.id}")
        lines.extend(command_line(fmu, call) for call in case.calls)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return cases


# -- running and reading the output -------------------------------------------------------
@dataclass
class Result:
    status: int
    values: list
    seconds: float
    messages: list[tuple[int, str]]


@dataclass
class Run:
    """One host's run of one FMU's script: the results of each case, and how it ended."""
    cases: dict[str, list[Result]]
    returncode: int
    stderr: str


def parse(output: str) -> dict[str, list[Result]]:
    cases, current, messages = {}, None, []
    for line in output.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "case":
            current, messages = cases.setdefault(rest, []), []
        elif kind == "log":
            status, _, text = rest.partition(" ")
            messages.append((int(status), text))
        elif kind == "call" and current is not None:
            fields_ = rest.split()
            seconds = float(fields_[-1].partition("=")[2])
            current.append(Result(int(fields_[0]), fields_[1:-1], seconds, messages))
            messages = []
    return cases


@pytest.fixture(scope="session")
def spec_host(tmp_path_factory) -> Path:
    return compile_c_host(tmp_path_factory.mktemp("spec-host"), HOST_SOURCE)


@pytest.fixture(scope="session")
def spec_runs(tmp_path_factory, spec_host):
    """(variant, host, model) -> Run, each run once per session."""
    runs, fmus = {}, {}

    def fmu_of(variant: str, model: str) -> Fmu:
        if (variant, model) not in fmus:
            base = tmp_path_factory.mktemp(f"{variant}-{model}")
            directory = Path(extract(str(variant_fmu(variant, model)), str(base / "fmu")))
            fmus[variant, model] = Fmu(variant, model, directory, base / "copies")
        return fmus[variant, model]

    def run(variant: str, host: str, model: str) -> tuple[Fmu, Run]:
        fmu = fmu_of(variant, model)
        if (variant, host, model) not in runs:
            script = fmu.copies.parent / f"script-{host}.txt"
            write_script(fmu, script)
            command = ([sys.executable, str(RUNNER), str(script)] if host == "fmpy" else
                       [str(spec_host), str(script)])
            environment = None if host == "fmpy" else BARE_ENVIRONMENT
            process = subprocess.run(command, capture_output=True, text=True, timeout=900,
                                     env=environment)
            runs[variant, host, model] = Run(parse(process.stdout), process.returncode,
                                             process.stderr)
        return fmu, runs[variant, host, model]
    return run


def _matches(expected, got: str) -> bool:
    if isinstance(expected, float):
        value = float(got)
        return value == expected or abs(value - expected) <= 1e-12 * abs(expected)
    return int(got) == int(expected)


def check_case(case: Case, run: Run, where: str) -> None:
    results = run.cases.get(case.id)
    ended = (f"exit status {run.returncode}"
             + (f" ({signal.Signals(-run.returncode).name})" if run.returncode < 0 else "")
             + (f", stderr: {run.stderr[-1500:]}" if run.stderr else ""))
    assert results is not None, f"{where}: the host never ran this case: {ended}"
    assert len(results) == len(case.calls), (
        f"{where}: the host stopped after call {len(results)} of {len(case.calls)}: {ended}")
    recorded = {}
    for index, (call, result) in enumerate(zip(case.calls, results)):
        what = (f"{where}, call {index + 1} {call.function}{call.args!r}: status "
                f"{result.status}, values {result.values}, messages {result.messages}")
        assert result.status == call.status, f"{what}: expected status {call.status}"
        for fragment in call.fragments:
            assert any(fragment in text for _, text in result.messages), \
                f"{what}: no message holds {fragment!r}"
        if call.status >= fmi_spec.ERROR and call.function != "handle":
            assert all("\n" not in text for _, text in result.messages)
        if call.values is not None:
            assert len(result.values) == len(call.values) and all(
                _matches(e, g) for e, g in zip(call.values, result.values)), \
                f"{what}: expected values {call.values}"
        if call.record:
            recorded[call.record] = result.values
        if call.same_as:
            assert result.values == recorded[call.same_as], \
                f"{what}: expected the values of {call.same_as!r}: {recorded[call.same_as]}"
        if call.within is not None:
            assert result.seconds <= call.within, f"{what}: took {result.seconds} s"


# The variants built now (conftest.py builds before collection): the cases of the others are
# not collected; test_variant_is_built says why they do not run.
BUILT = [v for v in (PYTHONFMU, NATIVE) if all(variant_fmu(v, m).exists() for m in MODELS)]
ITEMS = [pytest.param(variant, host, model, case, id=f"{variant}-{host}-{model}-{case.id}")
         for variant in BUILT for host in HOSTS for model in sorted(MODELS) for case in CASES
         if variant in case.variants and (case.models is None or model in case.models)]


@pytest.mark.parametrize("variant", (PYTHONFMU, NATIVE))
def test_variant_is_built(variant):
    missing = [str(variant_fmu(variant, m).relative_to(PROJECT_ROOT)) for m in sorted(MODELS)
               if not variant_fmu(variant, m).exists()]
    if missing:
        pytest.skip(f"the FMI cases do not run on the {variant} variant: {', '.join(missing)} "
                    "not built")


@pytest.mark.parametrize("variant, host, model, case", ITEMS)
def test_fmi_case(spec_runs, variant, host, model, case):
    fmu, run = spec_runs(variant, host, model)
    reason = skip_reason(fmu, case)
    if reason:
        pytest.skip(reason)
    check_case(case, run, f"{case.id} ({case.rule}) on the {variant} {model} in the {host} "
                          "host")


@pytest.mark.parametrize("variant", BUILT)
@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.parametrize("model", sorted(MODELS))
def test_every_script_runs_to_its_end(spec_runs, variant, host, model):
    """No refusal crashes either host: each ran its whole script and exited 0."""
    _, run = spec_runs(variant, host, model)
    assert run.returncode == 0, run.stderr[-3000:]


# -- a Python host's Ctrl-C inside an FMU call ---------------------------------------------
INTERRUPT_SCRIPT = textwrap.dedent("""
    import os, signal, sys, threading
    sys.path[:0] = {paths!r}
    from fmu_helpers import RecordedFmu
    outcome = "no interrupt landed inside a step"
    with RecordedFmu({fmu!r}) as plant:
        plant.initialize(h_max=1e-5)  # 1000 blocks per 0.01 s: a step of some milliseconds
        do_step, component, k = plant.fmu.dll.fmi2DoStep, plant.fmu.component, 0
        for attempt in range(20):
            timer = threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT))
            timer.start()
            try:
                while do_step(component, k * 0.01, 0.01, 1) == 0:
                    k += 1
                outcome = "a step failed: " + plant.errors()[-1].text
                break
            except KeyboardInterrupt:
                timer.join()
                errors = plant.errors()
                if not errors:
                    continue  # it landed in this host's own code, between two calls
                # It landed inside a step, which ended with fmi2Error (the instance is in
                # state error now) and raised KeyboardInterrupt here right after.
                status = do_step(component, k * 0.01, 0.01, 1)
                outcome = f"{{errors[0].text}} | then {{status}}: {{plant.errors()[-1].text}}"
                break
    print(outcome)
""")


def test_a_ctrl_c_inside_a_step_ends_it_with_an_error_and_reaches_the_host():
    """docs/fmi-behaviour.md: a KeyboardInterrupt raised in the FMU's Python code ends the
    call with fmi2Error, its effects undone, and is raised again in the host's own code."""
    script = INTERRUPT_SCRIPT.format(paths=[str(TESTS), str(PROJECT_ROOT / "fmus" / "common")],
                                     fmu=str(variant_fmu(PYTHONFMU, "AuvmsPlant")))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.strip() == (
        "interrupted (KeyboardInterrupt): fmi2DoStep was not carried out | then 3: fmi2DoStep "
        "not allowed in state error (an earlier call returned fmi2Error: call fmi2Reset or "
        "fmi2SetFMUstate first)"), result.stdout + result.stderr[-2000:]
