"""omni_toolbox.prove: Frama-C Eva on an exported folder, driven by the header's contract."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from omni_toolbox.cli import cli
from omni_toolbox.codegen import export_controller
from omni_toolbox.codegen.fixed.export import export_fixed
from omni_toolbox.exceptions import InputFileError, ToolchainError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams
from omni_toolbox.prove import (
    DEBIAN_PACKAGE,
    WP_PACKAGES,
    ProofResult,
    describe,
    driver_text,
    prove_export,
)
from omni_toolbox.prove import run as prove_run

ROBOT = RobotParams.default()
GAINS = Gains.default()

needs_frama_c = pytest.mark.skipif(
    shutil.which("frama-c") is None,
    reason=f"frama-c not on PATH (Debian package {DEBIAN_PACKAGE})",
)
needs_wp = pytest.mark.skipif(
    any(shutil.which(name) is None for name in WP_PACKAGES),
    reason=f"why3 or z3 not on PATH (Debian packages {' '.join(WP_PACKAGES)})",
)


@pytest.fixture(
    scope="module",
    params=[("ismc", "baked"), ("pid", "baked"), ("ismc", "vector"), ("pid", "vector")],
    ids=str,
)
def fixed_export(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    kind, parameters = request.param
    directory = tmp_path_factory.mktemp(f"prove-{kind}-{parameters}") / "export"
    export_fixed(ROBOT, GAINS, directory, kind=kind, parameters=parameters)
    return directory


def test_driver_reads_the_header_and_covers_every_call(tmp_path: Path) -> None:
    export_controller(ROBOT, GAINS, tmp_path, kind="ismc", real="float", parametric=True)
    info = describe(tmp_path)
    assert (info.api, info.real, info.wheels, info.parameters) == ("omni_ismc", "float", 3, 31)
    text = driver_text(info)
    # every input any bit pattern (NaN and +-Inf included), every call the header allows
    assert "Frama_C_make_unknown((char *) v, (size_t) n * sizeof (float))" in text
    for call in ("omni_ismc_reset(&st,", "omni_ismc_step(&st,", "omni_ismc_set_parameters(&st, p)"):
        assert call in text
    assert "fc_any(st.p, OMNI_ISMC_N_PARAMETERS);" in text  # write st.p, then reset
    assert "Frama_C_interval(0, 3)" in text
    assert re.search(r"assert step_refused: voltage\[0\] == 0 .* s\[2\] == 0;", text)
    # a vector's limit: the largest set_parameters accepts, sqrt(FLT_MAX)
    assert "-1.8446742974197924e19f <= voltage[0] <= 1.8446742974197924e19f" in text


def test_describe_refuses_a_folder_without_an_export(tmp_path: Path) -> None:
    (tmp_path / "other.h").write_text("int f(void);\n")
    with pytest.raises(InputFileError, match=r"expected one exported header .* found 0"):
        describe(tmp_path)


def test_missing_frama_c_is_one_line_naming_the_package(monkeypatch, tmp_path: Path) -> None:
    monkeypatch.setattr(prove_run.shutil, "which", lambda name: None)
    with pytest.raises(ToolchainError, match="install the Debian package frama-c-base"):
        prove_run.require_frama_c()
    out = tmp_path / "export"
    result = CliRunner().invoke(cli, ["export", "--out", str(out), "--prove"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "frama-c-base" in lines[0]
    assert not out.exists()  # checked before anything is written


def test_json_needs_pil_or_prove(tmp_path: Path) -> None:
    result = CliRunner().invoke(cli, ["export", "--out", str(tmp_path / "e"), "--json"])
    assert result.exit_code == 2 and "--json needs --pil TARGET or --prove" in result.output


@pytest.mark.slow
@needs_frama_c
def test_fixed_baked_export_is_proven_free_of_alarms(fixed_export: Path) -> None:
    proof = prove_export(fixed_export)
    assert proof.alarms == () and proof.passed, proof.format()
    api = proof.api
    vector = "set_parameters" in (fixed_export / f"{api}.h").read_text()
    expected = {f"{api}_reset", f"{api}_step"} | ({f"{api}_set_parameters"} if vector else set())
    assert set(proof.reached) == expected and proof.missing == ()
    functions = {f.function: f for f in proof.functions}
    # the two status assertions of the step and Frama_C_interval's precondition
    assert (functions["main"].proven, functions["main"].total) == (3, 3)
    # the header's ACSL contract of the step: refused and within_limit, both valid
    assert (functions[f"{api}_step"].proven, functions[f"{api}_step"].total) == (2, 2)
    assert "ensures refused:" in (fixed_export / f"{api}.h").read_text()
    assert "-eva-precision 1" in proof.settings
    assert proof.verdict().startswith(f"proof of {api} (fixed): PROVEN: 0 alarms")
    assert proof.to_dict()["passed"] is True
    _assert_state_claims_proven(proof, expected, vector)


def _assert_state_claims_proven(proof: ProofResult, exported: set[str], vector: bool) -> None:
    """Every exported function's claims on the state of a refused call proven."""
    assert proof.state_proven and proof.state_writes == (), proof.format()
    claims = {(c.function, c.claim.split(":")[0]) for c in proof.state_claims}
    api = proof.api
    expected = {(f"{api}_step", "nonzero status")}
    if vector:
        expected |= {
            (f"{api}_set_parameters", "nonzero status"),
            (f"{api}_reset", "ERR_PARAMETER"),
            (f"{api}_reset", "ERR_INPUT/ERR_NUMERIC"),
        }
    else:
        expected.add((f"{api}_reset", "nonzero status"))
    assert claims == expected and {c.function for c in proof.state_claims} == exported
    assert all(c.status in {"Valid", "Dead"} for c in proof.state_claims)
    text = proof.format()
    assert "proved under the absence of run-time errors established by the first run" in text
    assert f"{api}_step  " in text and "no element of the state written: proven" in text
    state = proof.to_dict()["state_on_refusal"]
    assert isinstance(state, dict) and state["proven"] is True
    assert [c["function"] for c in state["claims"]] == [c.function for c in proof.state_claims]


BREAKS = {
    # the min that bounds the interpolation for the analysis: without it Eva cannot bound
    # sin and cos by 1, and the products with them may overflow (imprecision, reported)
    "sin/cos bound removed": (r"return v < 1073741824 \? v : 1073741824;", "return v;"),
    # a real overflow: the step no longer checks ref[0], so ref[0] - pose[0] can leave int32
    "range check removed": (
        r"(n6 < -805306368\n\s*)\|\| n10 > 671088640 \|\| n10 < -671088640\n\s*",
        r"\1",
    ),
}


@pytest.mark.slow
@needs_frama_c
@pytest.mark.parametrize("name", sorted(BREAKS))
def test_a_broken_generator_makes_the_proof_report_an_alarm(name: str, tmp_path: Path) -> None:
    directory = tmp_path / "export"
    # the fast lowering: its 15-bit products of sin and cos need |sin|, |cos| <= 1
    export_fixed(ROBOT, GAINS, directory, kind="ismc", lowering="fast")
    assert prove_export(directory).passed  # the control: unbroken, it is proven
    source = directory / "omni_ismc.c"
    pattern, replacement = BREAKS[name]
    text, count = re.subn(pattern, replacement, source.read_text(), count=1)
    assert count == 1, f"the export no longer has the line that {name!r} breaks"
    source.write_text(text)
    proof = prove_export(directory)
    assert not proof.passed
    kinds = {(a.function, a.kind) for a in proof.alarms}
    assert ("omni_ismc_step", "signed_overflow") in kinds, proof.format()
    assert "NOT PROVEN" in proof.verdict()


def test_one_pointer_rule_s_must_not_be_null(tmp_path: Path) -> None:
    # The rule the README states: no argument may be NULL, s included; the fixed-point
    # header says the same and its code no longer tests s (the float header already did).
    fixed = export_fixed(ROBOT, GAINS, tmp_path / "fixed", kind="pid", lowering="fast")
    header, source = fixed.header.read_text(), fixed.source.read_text()
    assert "(none may be NULL,\n * s included)" in header and "s may be NULL" not in header
    assert "s != 0" not in source and "s == 0" not in source
    floating = export_controller(ROBOT, GAINS, tmp_path / "float", kind="pid", real="float")
    assert "none may\n * be NULL" in floating.header.read_text()
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert "no argument may be NULL, `s` included" in readme


# ---- float and double exports ----


@pytest.fixture(
    scope="module",
    params=[
        (real, kind, parametric)
        for real in ("float", "double")
        for kind in ("ismc", "pid")
        for parametric in (False, True)
    ],
    ids=lambda p: f"{p[0]}-{p[1]}-{'vector' if p[2] else 'baked'}",
)
def float_export(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    real, kind, parametric = request.param
    directory = tmp_path_factory.mktemp(f"prove-{real}-{kind}") / "export"
    export_controller(ROBOT, GAINS, directory, kind=kind, real=real, parametric=parametric)
    return directory


def test_float_header_states_the_status_contract_in_acsl(tmp_path: Path) -> None:
    baked = export_controller(ROBOT, GAINS, tmp_path / "baked", kind="ismc", real="float")
    header = baked.header.read_text()
    contract = header[header.index("/*@ ensures refused:") : header.index("int omni_ismc_step(")]
    assert "\\result != OMNI_ISMC_OK\n      ==> voltage[0] == 0" in contract
    assert "&& s[2] == 0;" in contract
    assert (
        "ensures within_limit: \\result == OMNI_ISMC_OK\n      ==> \\is_finite(voltage[0])"
        in contract
    )
    assert "-OMNI_ISMC_VOLTAGE_LIMIT <= voltage[2] <= OMNI_ISMC_VOLTAGE_LIMIT;" in contract
    assert "#define OMNI_ISMC_VOLTAGE_LIMIT 24.0f" in header
    vector = export_controller(
        ROBOT, GAINS, tmp_path / "vector", kind="pid", real="double", parametric=True
    )
    # any accepted limit is at most sqrt(DBL_MAX): the vector's bound
    assert "-1.3407807929942596e+154 <= voltage[0] <= 1.3407807929942596e+154" in (
        vector.header.read_text()
    )
    # the clips' contracts, which Eva uses and WP proves, precede their bodies
    source = baked.source.read_text()
    assert source.index("static casadi_real casadi_fmax(casadi_real x, casadi_real y);") < (
        source.index("static casadi_real casadi_fmax(casadi_real x, casadi_real y) {")
    )
    assert describe(tmp_path / "baked").contracted == ("casadi_fmax", "casadi_fmin")


def test_float_proof_without_z3_is_one_line_naming_the_packages(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    real_which = shutil.which
    monkeypatch.setattr(
        prove_run.shutil, "which", lambda name: None if name == "z3" else real_which(name)
    )
    if real_which("frama-c") is None:
        monkeypatch.setattr(prove_run, "require_frama_c", lambda: "frama-c")
    with pytest.raises(ToolchainError, match=r"needs z3 .*apt-get install why3 z3"):
        prove_run.require_wp()
    out = tmp_path / "export"
    result = CliRunner().invoke(cli, ["export", "--real", "float", "--out", str(out), "--prove"])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "why3 z3" in lines[0]
    assert not out.exists()  # checked before anything is written


@pytest.mark.slow
@needs_frama_c
@needs_wp
def test_float_and_double_exports_are_proven_free_of_alarms(float_export: Path) -> None:
    proof = prove_export(float_export)
    assert proof.alarms == () and proof.passed, proof.format()
    api = proof.api
    vector = "set_parameters" in (float_export / f"{api}.h").read_text()
    expected = {f"{api}_reset", f"{api}_step"} | ({f"{api}_set_parameters"} if vector else set())
    assert set(proof.reached) == expected and proof.missing == ()
    functions = {f.function: f for f in proof.functions}
    # the driver's two status assertions (finite voltages within the limit on status 0)
    # and Frama_C_interval's precondition
    assert (functions["main"].proven, functions["main"].total) == (3, 3)
    # the header's contract of the step: refused and within_limit, both valid
    assert (functions[f"{api}_step"].proven, functions[f"{api}_step"].total) == (2, 2)
    # the clips' contracts (three behaviors, complete, disjoint, assigns), proven by WP
    for clip in ("casadi_fmax", "casadi_fmin"):
        assert functions[clip].proven == functions[clip].total >= 4, proof.format()
    assert proof.wp_goals is not None and proof.wp_goals[0] == proof.wp_goals[1] > 0
    assert proof.wp_functions == ("casadi_fmax", "casadi_fmin")
    assert "WP on the bodies of casadi_fmax, casadi_fmin" in proof.format()
    assert "-warn-special-float none" in proof.settings and "-wp-prover z3" in proof.settings
    assert proof.verdict().startswith(f"proof of {api} ({proof.real}): PROVEN: 0 alarms")
    assert proof.to_dict()["wp_goals"] == {"proven": proof.wp_goals[0], "total": proof.wp_goals[1]}
    _assert_state_claims_proven(proof, expected, vector)


FLOAT_BREAKS = {
    # the NaN test of the heading wrap: a NaN theta_des reaches ceil's conversion to long
    "heading NaN test removed": (
        ("ismc", "float", False),
        r" && theta_des == theta_des",
        "",
        ("casadi_ceil", "is_nan_or_infinite"),
    ),
    # the upper range check of set_parameters: a voltage limit p may then be any float,
    # and the header's bound on the voltages (the largest accepted limit) fails
    "parameter range check removed": (
        ("pid", "float", True),
        r" && p\[i\] <= 1\.844674352395373e\+19f",
        "",
        ("omni_pid_step", "postcondition"),
    ),
    # a false clip contract (fmax's larger case: a result strictly below x, where it is
    # x): WP refuses it, and Eva's use of it does not make it proven
    "false clip contract": (
        ("ismc", "double", False),
        r"&& \\le_double\(\\result, x\);",
        r"&& \\lt_double(\\result, x);",
        None,
    ),
}


@pytest.mark.slow
@needs_frama_c
@needs_wp
@pytest.mark.parametrize("name", sorted(FLOAT_BREAKS))
def test_a_broken_float_generator_makes_the_proof_report_an_alarm(
    name: str, tmp_path: Path
) -> None:
    (kind, real, parametric), pattern, replacement, expected = FLOAT_BREAKS[name]
    directory = tmp_path / "export"
    result = export_controller(
        ROBOT,
        GAINS,
        directory,
        kind=kind,
        real=real,
        parametric=parametric,  # type: ignore[arg-type]
    )
    assert prove_export(directory).passed  # the control: unbroken, it is proven
    text, count = re.subn(pattern, replacement, result.source.read_text(), count=1)
    assert count == 1, f"the export no longer has the text that {name!r} breaks"
    result.source.write_text(text)
    proof = prove_export(directory)
    assert not proof.passed and "NOT PROVEN" in proof.verdict()
    kinds = {(a.function, a.kind) for a in proof.alarms}
    if expected is None:  # the contract WP could not prove stays an unproven postcondition
        assert proof.wp_goals is not None and proof.wp_goals[0] < proof.wp_goals[1]
        assert ("casadi_fmax", "postcondition") in kinds, proof.format()
    else:
        assert expected in kinds, proof.format()


# ---- the state on a refused call (the two runs of omni_toolbox.prove.unchanged) ----

STATE_BREAKS = {
    # float: the step advances the integral before it refuses a heading out of range
    "float state written before refusing": (
        "    return OMNI_ISMC_ERR_INPUT;\n  }\n  casadi_f0(",
        "    st->x[0] = 0;\n    return OMNI_ISMC_ERR_INPUT;\n  }\n  casadi_f0(",
    ),
    # the step writes the integral before it refuses an input: marked, the claim fails
    "state written before refusing": (
        "    return OMNI_ISMC_ERR_INPUT;\n  }\n  const int32_t n11",
        "    st->acc[0] = 0;\n    return OMNI_ISMC_ERR_INPUT;\n  }\n  const int32_t n11",
    ),
    # the same write through another pointer (no st-> statement): the read-only run's
    # alarm, and no claim
    "state written through an alias": (
        "    return OMNI_ISMC_ERR_INPUT;\n  }\n  const int32_t n11",
        "    { int64_t *a = st->acc; a[0] = 0; }\n    return OMNI_ISMC_ERR_INPUT;\n  }\n"
        "  const int32_t n11",
    ),
}


def _state_on_refusal(directory: Path, work: Path) -> ProofResult:
    """Only the two runs on the state (the first run's alarms are not these tests'
    subject), as prove_export runs them."""
    info = describe(directory)
    settings = prove_run._state_settings(info)
    work.mkdir()
    claims, writes = prove_run._state_on_refusal(info, prove_run.require_frama_c(), work, settings)
    return ProofResult(
        info.api, info.real, (), (), "", ("-",), (), 0.0, state_claims=claims, state_writes=writes
    )


@pytest.mark.slow
@needs_frama_c
@pytest.mark.parametrize("name", sorted(STATE_BREAKS))
def test_a_write_to_the_state_before_a_refusal_is_not_proven(name: str, tmp_path: Path) -> None:
    directory = tmp_path / "export"
    if name.startswith("float"):
        result = export_controller(
            ROBOT, GAINS, directory, kind="ismc", real="float", parametric=True
        )
    else:
        result = export_fixed(ROBOT, GAINS, directory, kind="ismc", parameters="vector")
    control = _state_on_refusal(directory, tmp_path / "control")
    assert control.state_proven, control.format()  # unbroken: every claim proven
    pattern, replacement = STATE_BREAKS[name]
    text = result.source.read_text()
    assert text.count(pattern) == 1, f"the export no longer has the text {name!r} breaks"
    result.source.write_text(text.replace(pattern, replacement))
    proof = _state_on_refusal(directory, tmp_path / "broken")
    claims = {
        c.claim.split(":")[0] if c.function.endswith("_reset") else c.function: c
        for c in proof.state_claims
    }
    assert not proof.state_proven and not proof.passed
    assert not claims["omni_ismc_step"].proven, proof.format()
    assert "NOT proven" in proof.format()
    if name == "state written through an alias":
        # the write Eva found on the read-only state, which no st-> statement makes
        assert len(proof.state_writes) == 1 and "\\valid(" in proof.state_writes[0]
        assert not any(c.proven for c in proof.state_claims)
    else:
        assert proof.state_writes == ()
        # the other functions' claims still hold
        assert claims["omni_ismc_set_parameters"].proven and claims["ERR_PARAMETER"].proven
