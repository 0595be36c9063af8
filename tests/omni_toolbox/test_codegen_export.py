"""The export directory: layout, the documented header, names, precision, bad input."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from omni_toolbox import laws
from omni_toolbox.codegen import check_prefix, export_controller
from omni_toolbox.conventions import POSE, REFERENCE, VELOCITY
from omni_toolbox.exceptions import InputFileError, OmniToolboxError, ParameterError
from omni_toolbox.gains import Gains
from omni_toolbox.params import RobotParams

ROBOT = RobotParams.default()
GAINS = Gains.default()


@pytest.fixture(scope="module")
def ismc(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return export_controller(ROBOT, GAINS, tmp_path_factory.mktemp("ismc")).directory


def _code(text: str) -> str:
    """The C without comments."""
    return re.sub(r"/\*.*?\*/", "", text, flags=re.DOTALL)


def test_layout(ismc: Path) -> None:
    files = sorted(str(p.relative_to(ismc)) for p in ismc.rglob("*") if p.is_file())
    assert files == ["CMakeLists.txt", "Makefile", "example/main.c", "omni_ismc.c", "omni_ismc.h"]


def test_header_declares_the_api_exactly(ismc: Path) -> None:
    code = " ".join(_code((ismc / "omni_ismc.h").read_text()).split())
    assert "} omni_ismc_state;" in code
    assert (
        "int omni_ismc_reset(omni_ismc_state *st, const double pose[3], "
        "const double velocity[3], const double ref[9]);" in code
    )
    assert (
        "int omni_ismc_step(omni_ismc_state *st, const double pose[3], const double velocity[3], "
        "const double ref[9], double voltage[OMNI_ISMC_N_WHEELS], double s[3]);" in code
    )
    assert "#define OMNI_ISMC_N_WHEELS 3" in code
    # Two functions, nothing else: no parameter setter without run-time parameters.
    assert len(re.findall(r"\bint omni_ismc_\w+\(", code)) == 2
    assert "omni_ismc_real" not in code  # no unused typedef
    for name, value in (("OK", 0), ("ERR_INPUT", 1), ("ERR_NUMERIC", 2), ("ERR_PARAMETER", 3)):
        assert f"#define OMNI_ISMC_{name} {value}" in code
    struct = re.search(r"typedef struct \{(.*?)\} omni_ismc_state;", code).group(1)  # type: ignore[union-attr]
    assert "*" not in struct  # plain data, no pointers


def test_header_documents_orders_units_gains_and_origin(ismc: Path) -> None:
    header = (ismc / "omni_ismc.h").read_text()
    for name in (*POSE, *VELOCITY, *REFERENCE, *laws.state_names("ismc"), "u_1", "u_3"):
        assert re.search(rf"\b{name}\b", header), name
    assert "T_s = 0.001 s" in header and "+-24 V" in header
    assert "kp      = [100, 100, 100]" in header and "rho     = [2, 2, 20]" in header
    assert "mass                 = 6.0" in header
    import casadi

    assert "GENERATED" in header and f"CasADi {casadi.__version__}" in header
    assert "omni_toolbox.laws" in header
    assert "m/s, m/s, rad/s" in header and "eq. (22)" in header


def test_source_has_no_heap_and_no_writable_globals(ismc: Path) -> None:
    code = _code((ismc / "omni_ismc.c").read_text())
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", code)
    # File-scope data: only const tables (CasADi's sparsity patterns).
    for line in code.splitlines():
        if re.match(r"^static\b(?!.*\()", line):
            assert "const" in line, line


def test_prefix_renames_everything(tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path, kind="pid", prefix="robo")
    assert result.api == "robo_pid"
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == [
        "CMakeLists.txt",
        "Makefile",
        "robo_pid.c",
        "robo_pid.h",
    ]
    for path in result.files:
        assert "omni_" not in _code(path.read_text()), path.name
    assert "int robo_pid_step(robo_pid_state *st" in result.header.read_text()


def test_float_replaces_double_throughout(tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path, real="float")
    for path in (result.header, result.source):
        assert not re.search(r"\bdouble\b", _code(path.read_text())), path.name
    assert "const float ref[9], float voltage[OMNI_ISMC_N_WHEELS], float s[3]" in " ".join(
        result.header.read_text().split()
    )


def test_parametric_header_carries_the_design_parameters(tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path, parametric=True)
    header = result.header.read_text()
    assert f"#define OMNI_ISMC_N_PARAMETERS {len(laws.LAW_PARAMETERS)}" in header
    block = header[header.index("#define OMNI_ISMC_DEFAULT_PARAMETERS") :].split("}")[0]
    values = [float(v) for v in re.findall(r"[-+]?\d[\d.e+-]*", block.split("{")[1])]
    assert values == pytest.approx(list(laws.law_parameters(ROBOT, GAINS)), rel=1e-15)
    assert re.search(r"p\[23\] lambda_theta +unused \(1/s\)", header)  # SMC's, not the ISMC's
    assert re.search(r"p\[24\] mass +> 0 +kg", header)
    assert re.search(r"p\[11\] phi_theta +>= 0", header)
    code = " ".join(_code(header).split())
    assert (
        "int omni_ismc_set_parameters(omni_ismc_state *st, "
        "const double p[OMNI_ISMC_N_PARAMETERS]);" in code
    )
    assert "#define OMNI_ISMC_N_DERIVED 10" in code
    block = header[header.index("#define OMNI_ISMC_DEFAULT_DERIVED") :].split("}")[0]
    derived = [float(v) for v in re.findall(r"[-+]?\d[\d.e+-]*", block.split("{")[1])]
    assert 1.0 / ROBOT.mass in derived and 1.0 / GAINS.axes[0].kp in derived


def test_export_is_reproducible(ismc: Path, tmp_path: Path) -> None:
    again = export_controller(ROBOT, GAINS, tmp_path)
    for path in again.files:
        assert path.read_text() == (ismc / path.relative_to(tmp_path)).read_text()


@pytest.mark.parametrize("prefix", ["1omni", "omni-x", "int", "", "a__b", "omni_", "casadi_x", 3])
def test_bad_prefix_is_rejected(prefix: object) -> None:
    with pytest.raises(ParameterError, match="prefix must be a C identifier"):
        check_prefix(prefix)


def test_good_prefix_is_kept() -> None:
    assert check_prefix("motor2_ctl") == "motor2_ctl"


def test_bad_arguments(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("")
    with pytest.raises(InputFileError, match="is a file"):
        export_controller(ROBOT, GAINS, a_file)
    with pytest.raises(ParameterError, match="controller must be one of ismc, pid, sta, got 'smc'"):
        export_controller(ROBOT, GAINS, tmp_path, kind="smc")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="real must be one of double, float"):
        export_controller(ROBOT, GAINS, tmp_path, real="long double")  # type: ignore[arg-type]
    with pytest.raises(OmniToolboxError):
        export_controller(ROBOT, GAINS, a_file / "below")


@pytest.mark.parametrize("kind", ["ismc", "pid"])
def test_header_states_the_sample_time_once_and_the_rules(kind: str, tmp_path: Path) -> None:
    result = export_controller(ROBOT, GAINS, tmp_path, kind=kind)  # type: ignore[arg-type]
    header = result.header.read_text()
    # T_s is stated in one place: the SAMPLE_TIME macro's line.
    assert len([line for line in header.splitlines() if re.search(r"\b0\.001\b", line)]) == 1
    assert f"#define OMNI_{kind.upper()}_SAMPLE_TIME 0.001  /* T_s = 0.001 s */" in header
    assert "none may\n * be NULL" in header and "must not overlap" in header
    assert "wrapped to\n * (-pi, pi]" in header and "may each be wrapped or not" in header
    # The PID reset does not make s = 0 (that is the ISMC's eq. (22)).
    assert ("eq. (22)" in header) == (kind == "ismc")
    assert ("int e = 0" in header) == (kind == "pid")


def test_header_says_when_the_gains_are_not_certified(tmp_path: Path) -> None:
    uncertified = dataclasses.replace(
        Gains.default(), certified=False, certificate="not certified: the drives saturate (x)"
    )
    result = export_controller(RobotParams.default(), uncertified, tmp_path / "u")
    header = next(p for p in result.files if p.name.endswith(".h")).read_text()
    assert "NOT CERTIFIED: the drives saturate (x)." in header
    unknown = export_controller(RobotParams.default(), Gains.default(), tmp_path / "c")
    text = next(p for p in unknown.files if p.name.endswith(".h")).read_text()
    assert "NOT CERTIFIED" not in text and "CERTIFIED:" not in text
    # A certified design's header says what is claimed, and for which timing.
    claim = "certified (layer bound, no computation delay (...)): for every plant of the box"
    sealed = dataclasses.replace(Gains.default(), certified=True, certificate=claim)
    result = export_controller(RobotParams.default(), sealed, tmp_path / "s")
    header = next(p for p in result.files if p.name.endswith(".h")).read_text()
    assert "CERTIFIED: (layer bound, no computation delay (...)): for every plant of" in header


def test_baked_header_lists_only_the_status_codes_it_returns(ismc: Path) -> None:
    header = (ismc / "omni_ismc.h").read_text()
    assert "every function returns one of OK, ERR_INPUT, ERR_NUMERIC. */" in header
    assert "#define OMNI_ISMC_ERR_PARAMETER 3  /* not returned by this export" in header
    assert "(set_parameters, reset)" not in header and "set_parameters" not in header
    assert "Before any\n   reset, a state from OMNI_ISMC_STATE_INIT steps from x = 0" in header
