"""Property-based fuzzing of every public function and option (issue 9): whatever the arguments, a call ends in a
``KinecalError`` subclass or ``MemoryError``, or returns finite results that agree with an independent check — never
an untyped error, a non-finite result, an abort or a hang.

The default run draws a bounded number of examples; ``pytest -m slow tests/test_fuzz.py`` runs many more, in
subprocesses with a time limit, so that an abort or a hang is reported as a failure instead of killing the run.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import kinecal
from kinecal import KinecalError, Robot
from kinecal.simulate import random_joints, simulate_positions

EXAMPLES = int(os.environ.get("KINECAL_FUZZ_EXAMPLES", "60"))
ROBOT = Robot.load("kuka_kr6_r700_sixx")
SMALL = Robot.from_dh([0.3, 0.2], [0.0, 0.0], [0.1, 0.0], [0.0, 0.0])

huge = st.sampled_from([10**400, -(10**30), 2**64, 1e308, -1e308, float("nan"), float("inf"), 1e-320])
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(width=64), huge, st.text(max_size=4), st.binary(max_size=3)
)


@st.composite
def anything(draw: st.DrawFn) -> object:
    """A value of any kind a user might pass: scalars, arrays of any dtype and shape, ragged lists, masked and
    unaligned arrays, mappings."""
    k = draw(st.integers(0, 8))
    if k == 0:
        return draw(scalars)
    if k == 1:
        shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7))
        dt = draw(st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128]))
        return draw(hnp.arrays(dt, shape))
    if k == 2:
        return draw(st.lists(st.lists(st.floats(width=64), max_size=7), max_size=4))
    if k == 3:
        a = draw(hnp.arrays(np.float64, (3, 6), elements=st.floats(-3, 3)))
        return np.ma.masked_array(a, mask=a > 1)
    if k == 4:
        buf = np.zeros(3 * 6 * 8 + 1, dtype=np.uint8)
        return np.frombuffer(buf.data, dtype=np.float64, count=18, offset=1).reshape(3, 6)
    if k == 5:
        return draw(st.dictionaries(st.sampled_from(["j2.a", "j9.a", "base.x", "target.b.x", ""]), scalars, max_size=3))
    if k == 6:
        return draw(hnp.arrays(np.float64, (draw(st.integers(0, 4)), 6), elements=st.floats(-4, 4)))
    if k == 7:
        return draw(st.lists(st.sampled_from(["j2.*", "nope", "base.*", "", "*"]), max_size=3))
    return draw(st.sampled_from(["position", "pose", "target", "relative", "lm", "svd", "huber", "mm", "deg", "x"]))


def _finite(v: object, what: str) -> None:
    if isinstance(v, np.ndarray) and v.dtype.kind == "f":
        assert np.isfinite(v).all(), f"{what}: non-finite values"
    elif isinstance(v, float):
        assert math.isfinite(v), f"{what}: {v}"


def _check_robot_result(name: str, robot: Robot, out: object, q: object) -> None:
    """Results of the kinematics must be finite and agree with each other."""
    _finite(out, name)
    if name in ("fk", "positions") and isinstance(out, np.ndarray):
        qq = np.asarray(q, dtype=float)
        p = robot.positions(qq)
        t = robot.fk(qq)
        np.testing.assert_allclose(p, t[..., :3, 3], rtol=0, atol=1e-9 * (1 + np.abs(p).max(initial=0)))
    if isinstance(out, Robot):
        assert np.isfinite(out.values).all()
        assert np.isfinite(out.fk(np.zeros(out.n_joints))).all()


def _call(fn: Callable[[], object]) -> object:
    try:
        return fn()
    except (KinecalError, MemoryError):
        return None


ROBOT_CALLS: dict[str, Callable[[Robot, Any, Any], object]] = {
    "fk": lambda r, a, b: r.fk(a, base=b if isinstance(b, bool) else True),
    "positions": lambda r, a, b: r.positions(a, tool=b),
    "identification_jacobian": lambda r, a, b: r.identification_jacobian(a, b),
    "identification_jacobian_pose": lambda r, a, b: r.identification_jacobian(a, "all", kind=b),
    "joint_jacobian": lambda r, a, b: r.joint_jacobian(a, base=b),
    "with_values": lambda r, a, b: r.with_values(a),
    "with_parameters": lambda r, a, b: r.with_parameters(a if isinstance(a, dict) else {"j2.a": a}),
    "with_identify": lambda r, a, b: r.with_identify(a),
    "with_tool": lambda r, a, b: r.with_tool(a),
    "with_base": lambda r, a, b: r.with_base(a),
    "select": lambda r, a, b: r.select(a),
    "to_toml": lambda r, a, b: r.to_toml(a, b),
    "from_dh": lambda r, a, b: Robot.from_dh(a, a, a, a, beta=b),
    "from_dh_frames": lambda r, a, b: Robot.from_dh([0.1, 0.2], [0, 0], [0, 0], [0, 0], base=a, tool=b, gain=a),
    "from_dh_types": lambda r, a, b: Robot.from_dh([0.1], [0], [0], [0], joint_types=a, limits=b, convention=b),
    "load": lambda r, a, b: Robot.load(a),
    "from_toml_str": lambda r, a, b: Robot.from_toml_str(a if isinstance(a, str) else repr(a)),
}


@settings(max_examples=EXAMPLES * 5, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(which=st.sampled_from(sorted(ROBOT_CALLS)), a=anything(), b=anything(), small=st.booleans())
def test_robot_api(which: str, a: object, b: object, small: bool) -> None:
    robot = SMALL if small else ROBOT
    out = _call(lambda: ROBOT_CALLS[which](robot, a, b))
    if out is not None:
        _check_robot_result(which.split("_pose")[0], robot, out, a)


OPTION_VALUES = {
    "method": st.one_of(st.sampled_from(["lm", "svd", "tikhonov"]), scalars),
    "free": st.one_of(st.none(), st.sampled_from([["j2.*"], ["nope"], [], "j3.a", ["target.*"]]), scalars),
    "subspace": st.one_of(st.booleans(), scalars),
    "rank_rtol": st.one_of(st.none(), scalars),
    "hayes_threshold": st.one_of(st.booleans(), scalars),
    "loss": st.one_of(st.sampled_from(["squared", "huber", "l1"]), scalars),
    "huber_k": scalars,
    "bounds": st.one_of(st.none(), anything()),
    "damping": scalars,
    "toward_nominal": st.one_of(st.booleans(), scalars),
    "sigma": st.one_of(st.none(), scalars),
    "sigma_orientation": st.one_of(st.none(), scalars),
    "max_iterations": st.one_of(st.integers(-2, 200), scalars),
    "return_jacobian": st.one_of(st.booleans(), scalars),
    "repeats": st.one_of(st.sampled_from(["average", "keep"]), scalars),
    "validate": st.one_of(st.none(), anything()),
}


@st.composite
def measurements(draw: st.DrawFn) -> object:
    if draw(st.integers(0, 4)) == 0:
        return draw(anything())
    n = draw(st.integers(0, 12))
    kind = draw(st.sampled_from(["position", "pose", "target", "relative", "bogus"]))
    q = draw(st.one_of(hnp.arrays(np.float64, (n, 6), elements=st.floats(-3, 3)), anything()))
    p = draw(st.one_of(hnp.arrays(np.float64, (n, 3), elements=st.floats(-2, 2)), anything()))
    quat = draw(st.one_of(st.none(), hnp.arrays(np.float64, (n, 4), elements=st.floats(-1, 1)), anything()))
    sigma = draw(st.one_of(st.none(), hnp.arrays(np.float64, (n,), elements=st.floats(-1, 1)), anything()))
    targets = draw(st.one_of(st.none(), st.lists(st.sampled_from(["a", "b"]), min_size=n, max_size=n)))
    sets = draw(st.one_of(st.none(), st.lists(st.sampled_from(["s", "t"]), min_size=n, max_size=n)))
    return kinecal.Measurements(kind, q, p, quaternions=quat, sigma=sigma, targets=targets, sets=sets)  # type: ignore[arg-type]


@settings(max_examples=EXAMPLES * 3, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(data=measurements(), opts=st.fixed_dictionaries({}, optional=OPTION_VALUES))
def test_calibrate_api(data: object, opts: dict[str, object]) -> None:
    res = _call(lambda: kinecal.calibrate(ROBOT, data, **opts))  # type: ignore[arg-type]
    if res is None:
        return
    assert isinstance(res, kinecal.CalibrationResult)
    _finite(res.x, "x")
    _finite(res.residuals, "residuals")
    assert np.isfinite(res.robot.values).all()
    # an independent check: the residuals are measured − predicted of the calibrated robot (position data)
    if data.kind == "position" and res.data_rows == list(range(len(data))):  # type: ignore[attr-defined]
        pred = res.robot.positions(np.asarray(data.joints, dtype=float))  # type: ignore[attr-defined]
        expect = (np.asarray(data.points, dtype=float) - pred).ravel()  # type: ignore[attr-defined]
        np.testing.assert_allclose(res.residuals, expect, atol=1e-9)
    assert res.verdict in ("pass", "warn", "fail")
    res.summary()
    res.to_json()


SIM_CALLS: dict[str, Callable[[Any, Any], object]] = {
    "simulate_positions": lambda a, b: simulate_positions(SMALL, a, seed=1, noise=b),
    "simulate_positions_kr6": lambda a, b: simulate_positions(ROBOT, 3, seed=2, min_height=a, fraction=b),
    "random_joints": lambda a, b: random_joints(SMALL, 2, np.random.default_rng(0), fraction=a, resolution_deg=b),
}


@settings(max_examples=EXAMPLES * 2, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(which=st.sampled_from(sorted(SIM_CALLS)), a=scalars, b=scalars)
@example(which="random_joints", a=1, b=1e-320)  # a denormal resolution overflowed the rounding (found by the fuzzer)
def test_simulation_api(which: str, a: object, b: object) -> None:
    out = _call(lambda: SIM_CALLS[which](a, b))
    if isinstance(out, kinecal.Measurements):
        _finite(out.points, "points")
    elif out is not None:
        _finite(out, which)


@settings(max_examples=EXAMPLES * 2, suppress_health_check=[HealthCheck.too_slow], deadline=None)
@given(
    argv=st.lists(
        st.sampled_from(
            [
                "robots",
                "show",
                "fk",
                "calibrate",
                "demo",
                "--json",
                "kuka_kr6_r700_sixx",
                "nope",
                "-o",
                "/nonexistent/x",
                "--method",
                "svd",
                "--bound",
                "j2.a=1mm",
                "--bound",
                "x",
                "--free",
                "j2.*",
                "--sigma-mm",
                "-1",
                "--length-unit",
                "m",
                "data/examples/kr6_joints.csv",
                "data/examples/kr6_tracker_ident.csv",
            ]
        ),
        max_size=6,
    )
)
def test_cli(argv: list[str]) -> None:
    """The command line returns a status for every argument list (argparse's own usage errors exit with 2)."""
    if "demo" in argv:
        return  # covered by test_calibration (slow for a fuzz loop)
    from kinecal.cli import main

    try:
        rc = main(argv)
    except SystemExit as e:  # argparse usage errors
        assert e.code in (0, 2)
        return
    assert rc in (0, 1, 2)


@pytest.mark.slow
@pytest.mark.parametrize("test", ["test_robot_api", "test_calibrate_api", "test_simulation_api", "test_cli"])
def test_long_fuzz_in_a_subprocess(test: str, root) -> None:
    """Many more examples, in a subprocess with a time limit: an abort or a hang fails this test (with its output)
    instead of killing the whole run."""
    env = {**os.environ, "KINECAL_FUZZ_EXAMPLES": "2000", "PYTHONWARNINGS": "error"}
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"tests/test_fuzz.py::{test}", "-x"]
    try:
        p = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=1500, check=False)
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"{test} hung (no result within {e.timeout} s): {e.stdout!r}")
    assert p.returncode == 0, f"{test} ended with {p.returncode}:\n{p.stdout[-4000:]}\n{p.stderr[-2000:]}"
