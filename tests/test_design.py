"""Configuration selection (kinecal.design): indices against numpy's SVD, DETMAX against brute force on small pools,
constraints, determinism, progress and cancellation, pool files, the `kinecal design` command, bad arguments."""

from __future__ import annotations

import itertools
import json
import math
import os
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import kinecal
from kinecal import _core, design
from kinecal.cli import main
from kinecal.exceptions import CancelledError, DataError, IdentifiabilityError, KinecalError
from kinecal.simulate import random_joints

TOOL = [0.03, 0.02, -0.1, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def kr6() -> kinecal.Robot:
    return kinecal.Robot.load("kuka_kr6_r700_sixx").with_tool(TOOL)


@pytest.fixture(scope="module")
def kr6_pool(kr6: kinecal.Robot) -> design.Pool:
    q = random_joints(kr6, 1500, np.random.default_rng(4))
    return design.Pool(kr6, q, sigma=10e-6)


def numpy_indices(rows: np.ndarray, sel: list[int]) -> dict[str, float]:
    """O1–O5 of the (already scaled) (N, r, m) rows of `sel`, from numpy's SVD: the independent reference."""
    j = rows[np.asarray(sel)].reshape(-1, rows.shape[2])
    s = np.linalg.svd(j, compute_uv=False)
    return {
        "O1": float(np.exp(np.mean(np.log(s))) / math.sqrt(len(sel))),
        "O2": float(s[-1] / s[0]),
        "O3": float(s[-1]),
        "O4": float(s[-1] ** 2 / s[0]),
        "O5": float(1.0 / np.sum(1.0 / s)),
        "log_det": float(2.0 * np.sum(np.log(s))),
    }


def test_indices_match_numpy_svd_with_rms_scaling() -> None:
    rng = np.random.default_rng(1)
    rows = rng.standard_normal((200, 3, 9)) * np.logspace(-3, 2, 9)
    pool = design.Pool.from_rows(rows)
    rms = np.sqrt(np.mean(rows**2, axis=(0, 1)))
    np.testing.assert_allclose(pool.scale, rms, rtol=1e-13)
    sel = list(rng.choice(200, 12, replace=False))
    got = design.indices(pool, sel)
    want = numpy_indices(rows / rms, sel)
    for k in design.INDEX_NAMES:
        assert got[k] == pytest.approx(want[k], rel=1e-10), k
    assert got.log_det == pytest.approx(want["log_det"], rel=1e-10)
    assert got.n_configurations == 12 and got.singular_values.shape == (9,)
    # raw rows directly, and "none" scaling
    assert design.indices(rows, sel).O1 == pytest.approx(want["O1"], rel=1e-10)
    raw = numpy_indices(rows, sel)
    assert design.indices(rows, sel, scaling="none").O3 == pytest.approx(raw["O3"], rel=1e-10)


def test_pool_from_robot_is_the_weighted_identification_jacobian(kr6: kinecal.Robot) -> None:
    q = random_joints(kr6, 50, np.random.default_rng(2))
    pool = design.Pool(kr6, q, sigma=2e-5, scaling="none")
    jac = kr6.identification_jacobian(q, kind="position").reshape(50, 3, -1) / 2e-5
    assert pool.names == kr6.identify and pool.n_params == len(kr6.identify) and len(pool) == 50
    sel = [0, 3, 7, 11, 20, 30, 31, 40, 45, 49]
    assert design.indices(pool, sel).O1 == pytest.approx(numpy_indices(jac, sel)["O1"], rel=1e-10)
    pose = design.Pool(kr6, q, kind="pose", sigma=1e-5, sigma_orientation=1e-4)
    assert pose.rows_per_candidate == 6


@pytest.mark.parametrize("n", [2, 3, 4])
def test_detmax_matches_brute_force_on_small_pools(n: int) -> None:
    """≥ 95 % of random small cases reach the brute-force optimum of det M, and none exceeds it."""
    rng = np.random.default_rng(10 + n)
    hits, cases = 0, 30
    for case in range(cases):
        size = int(rng.integers(n + 4, 17))
        m = 2 * n  # r = 3 rows per candidate: n candidates determine up to 3n parameters
        rows = rng.standard_normal((size, 3, m)) * rng.uniform(0.2, 3.0, (size, 1, 1))
        pool = design.Pool.from_rows(rows, scaling="none")
        combos = np.array(list(itertools.combinations(range(size), n)))
        j = rows[combos].reshape(len(combos), -1, m)
        best = float(np.linalg.slogdet(np.swapaxes(j, 1, 2) @ j)[1].max())
        got = design.detmax(pool, n, seed=case).indices.log_det
        assert got <= best + 1e-9 * abs(best)
        hits += got >= best - 1e-9 * abs(best)
    assert hits >= 0.95 * cases, f"{hits}/{cases} optimal"


def test_detmax_beats_random_selections_and_is_deterministic(kr6_pool: design.Pool) -> None:
    sel = design.detmax(kr6_pool, 40, seed=5)
    again = design.detmax(kr6_pool, 40, seed=5)
    np.testing.assert_array_equal(sel.selected, again.selected)
    assert len(sel) == 40 and len(set(sel.selected.tolist())) == 40
    assert sel.indices.O1 == pytest.approx(design.indices(kr6_pool, sel.selected).O1, rel=1e-12)
    rnd = design.random_indices(kr6_pool, 40, 20, seed=1)
    assert sel.indices.O1 > max(r.O1 for r in rnd)
    assert sel.joints is not None and sel.joints.shape == (40, 6)
    best = sel.starts[sel.best_start]
    assert best.objective == pytest.approx(sel.indices.log_det, rel=1e-10)  # the incremental ln det vs an SVD
    assert sel.objective == "O1" and sel.moves == sum(s.moves for s in sel.starts) > 0
    d = json.loads(json.dumps(sel.to_dict()))
    assert d["selected"] == sel.selected.tolist()


def test_incremental_objective_equals_from_scratch_without_refactorisation(kr6_pool: design.Pool) -> None:
    """Over a hundred rank updates with no scheduled refactorisation (a handful happen at the start design and
    around excursions): the start's incremental ln det still equals the SVD's to 1e-10."""
    sel = design.detmax(kr6_pool, 40, seed=9, starts=1, refactor_every=1_000_000)
    (start,) = sel.starts
    assert start.moves > 100 and start.refactors * 20 < start.moves
    assert start.objective == pytest.approx(sel.indices.log_det, rel=1e-10)


@pytest.mark.parametrize("index", ["O2", "O3", "O4", "O5"])
def test_other_objectives_improve_their_index(kr6: kinecal.Robot, index: str) -> None:
    pool = design.Pool(kr6, random_joints(kr6, 300, np.random.default_rng(8)))
    sel = design.detmax(pool, 30, index=index, seed=2, starts=1)  # type: ignore[arg-type]
    rnd = design.random_indices(pool, 30, 10, seed=3)
    assert sel.objective == index
    assert sel.indices[index] > np.median([r[index] for r in rnd])


def test_constraints_quota_must_include_distance_filter(kr6: kinecal.Robot) -> None:
    q = random_joints(kr6, 600, np.random.default_rng(7))
    groups = np.array(["A", "B", "C"])[np.arange(600) % 3]
    pool = design.Pool(kr6, q, groups=groups, must_include=[5, 9])
    assert pool.group_names == ["A", "B", "C"] and pool.n_groups == 3
    sel = design.detmax(pool, 36, per_group=12, min_distance=0.3, must_include=[100], seed=1)
    chosen = sel.selected.tolist()
    assert {5, 9, 100} <= set(chosen)
    assert sel.groups is not None and sorted(sel.groups.count(g) for g in "ABC") == [12, 12, 12]
    d = np.linalg.norm(q[chosen][:, None, :] - q[chosen][None, :, :], axis=2)
    assert d[np.triu_indices(36, 1)].min() >= 0.3
    rs = design.random_selection(pool, 36, per_group=[10, 12, 14], seed=3).tolist()
    assert {5, 9} <= set(rs) and [int((pool.groups[rs] == g).sum()) for g in range(3)] == [10, 12, 14]
    # a filter applied when the pool is built: only candidates with q1 > 0, mapped back by `origin`
    kept = design.Pool(kr6, q, filter=lambda j: j[:, 0] > 0)
    assert len(kept) == int((q[:, 0] > 0).sum())
    np.testing.assert_array_equal(kept.origin, np.flatnonzero(q[:, 0] > 0))
    s = design.detmax(kept, 30, seed=0)
    assert (q[s.origin, 0] > 0).all()
    np.testing.assert_array_equal(s.origin, kept.origin[s.selected])


def test_progress_callback_and_cancellation() -> None:
    rows = np.random.default_rng(3).standard_normal((20_000, 3, 31))
    pool = design.Pool.from_rows(rows)._p
    seen: list[_core.DetmaxProgress] = []

    def record(p: _core.DetmaxProgress) -> None:
        seen.append(p)

    _core.detmax(pool, 80, starts=1, progress=record, poll_interval=0.001)
    assert seen and all(p.starts == 1 and p.start == 0 for p in seen)
    assert [p.moves for p in seen] == sorted(p.moves for p in seen)
    with pytest.raises(CancelledError, match="returned False"):
        _core.detmax(pool, 80, starts=1, progress=lambda p: False, poll_interval=0.001)

    def boom(p: object) -> None:
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        _core.detmax(pool, 80, starts=1, progress=boom, poll_interval=0.001)


def test_rank_deficient_pool_is_an_identifiability_error(kr6: kinecal.Robot) -> None:
    q = random_joints(kr6, 200, np.random.default_rng(1))
    flange = kinecal.Robot.load("kuka_kr6_r700_sixx")  # no tool offset: some parameters are not observable
    with pytest.raises(IdentifiabilityError, match="rank"):
        design.detmax(design.Pool(flange, q), 40)


def test_pool_csv_round_trip(tmp_path, kr6: kinecal.Robot) -> None:
    q = random_joints(kr6, 7, np.random.default_rng(5))
    path = tmp_path / "pool.csv"
    design.write_selection_csv(path, kr6, q, samples=[f"s{i}" for i in range(7)], groups=list("abcabca"))
    table = design.read_pool_csv(path, kr6)
    np.testing.assert_allclose(table.joints, q, rtol=0, atol=1e-12)
    assert table.samples == [f"s{i}" for i in range(7)] and table.groups == list("abcabca")
    text = design.write_selection_csv(None, kr6, q, angle_unit="rad")
    assert text.splitlines()[0] == "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("q1_deg,q2_deg\n1,2\n", "lacks joint column"),
        ("q1,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n1,2,3,4,5,6\n", "has no unit"),
        ("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x\n1,2,3,4,5,6,7\n", "not a joint column"),
        ("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n1,2,3,4,5\n", ":2: expected 6 values"),
        ("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n1,2,x,4,5,6\n", "column 3"),
        ("q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n", "no data rows"),
        (
            "group,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n a ,1,2,3,4,5,6\n,1,2,3,4,5,6\n",
            ":3: column 1 `group` is empty",
        ),
        ("q1_mm,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n1,2,3,4,5,6\n", "unit must be one of"),
    ],
)
def test_pool_csv_errors_name_the_place(tmp_path, kr6: kinecal.Robot, text: str, message: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=message):
        design.read_pool_csv(path, kr6)


def test_cli_design(tmp_path, capsys) -> None:
    out, report = tmp_path / "sel.csv", tmp_path / "report.json"
    args = ["design", "kuka_kr6_r700_sixx", "--random", "400", "--select", "30", "--tool-mm", "30", "20", "-100"]
    assert main([*args, "-o", str(out), "--report", str(report), "--random-draws", "5"]) == 0
    text = capsys.readouterr().out
    assert "30 of 400 candidates chosen by DETMAX" in text and "O5" in text
    rep = json.loads(report.read_text())
    assert len(rep["selected"]) == 30 and rep["random"]["draws"] == 5
    assert rep["selection"]["indices"]["O1"] > rep["random"]["O1"]["max"]
    # the selection file is a pool file: choose again from it, keeping one of its samples
    keep = rep["selected"][0]
    pool_args = ["design", "kuka_kr6_r700_sixx", "--pool", str(out), "--select", "28", "--tool-mm", "30", "20", "-100"]
    assert main([*pool_args, "--must-include", keep, "--json", "--random-draws", "2"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert keep in again["selected"] and len(again["selected"]) == 28
    assert main([*pool_args, "--per-group", "2"]) == 2
    assert "--per-group needs groups" in capsys.readouterr().err


def test_cli_design_probing_datum_balls(tmp_path, capsys) -> None:
    """--targets: every candidate puts the TCP on a ball centre (Icli 2020 Table 2.1); 20 chosen per ball."""
    balls = tmp_path / "balls.csv"
    balls.write_text(
        "target,x_mm,y_mm,z_mm\nb1,-79.539,-330.141,17.531\nb2,-79.193,287.805,18.740\n"
        "b3,-79.650,-21.958,276.388\nb4,26.379,-21.676,170.489\n"
    )
    tool = ["--tool-mm", "14.3", "33.8", "97.443"]
    args = ["design", "kuka_kr6_r700_sixx", "--targets", str(balls), "--select", "40", "--per-group", "10", *tool]
    out = tmp_path / "sel.csv"
    assert main([*args, "-o", str(out), "--random-draws", "3"]) == 0
    assert "40 of" in capsys.readouterr().out
    robot = kinecal.Robot.load("kuka_kr6_r700_sixx").with_tool([0.0143, 0.0338, 0.097443, 0, 0, 0])
    table = design.read_pool_csv(out, robot)
    centres = np.array(
        [
            [-79.539, -330.141, 17.531],
            [-79.193, 287.805, 18.740],
            [-79.650, -21.958, 276.388],
            [26.379, -21.676, 170.489],
        ]
    )
    d = np.linalg.norm(robot.positions(table.joints)[:, None, :] - centres[None] / 1e3, axis=2)
    assert d.min(axis=1).max() < 1e-9  # each chosen configuration touches a ball
    assert len(table.joints) == 40 and sorted(table.groups).count("b1") == 10


_ROWS = np.random.default_rng(0).standard_normal((30, 3, 6))


@pytest.mark.parametrize(
    "call",
    [
        lambda: design.Pool.from_rows(_ROWS[:, :, 0]),
        lambda: design.Pool.from_rows(_ROWS, block_rows=3),
        lambda: design.Pool.from_rows(np.full((4, 3, 2), np.nan)),
        lambda: design.Pool.from_rows(_ROWS, scaling="max"),
        lambda: design.Pool.from_rows(_ROWS, scaling=[1.0, -1.0, 1, 1, 1, 1]),
        lambda: design.Pool.from_rows(_ROWS, groups=[1, 2]),
        lambda: design.Pool.from_rows(_ROWS, must_include=[30]),
        lambda: design.Pool.from_rows(_ROWS, must_include="0"),
        lambda: design.Pool.from_rows(_ROWS, filter=[True]),
        lambda: design.Pool.from_rows(_ROWS, filter=lambda q: q),
        lambda: design.Pool.from_rows(_ROWS, joints=np.zeros((29, 2))),
        lambda: design.Pool.from_rows("rows"),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 1),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 31),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, index="O9"),  # type: ignore[arg-type]
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, per_group=2),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, min_distance=0.1),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, min_distance=-1.0),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, seed=-1),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, starts=0),
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, start="best"),  # type: ignore[arg-type]
        lambda: design.detmax(design.Pool.from_rows(_ROWS), 5, progress=3),  # type: ignore[arg-type]
        lambda: design.detmax(_ROWS, 5),  # type: ignore[arg-type]
        lambda: design.indices(_ROWS, [0, 0, 1]),
        lambda: design.indices(_ROWS, [40]),
        lambda: design.random_selection(design.Pool.from_rows(_ROWS), 40),
    ],
)
def test_bad_arguments_raise_kinecal_errors(call) -> None:
    with pytest.raises(KinecalError):
        call()


# ----------------------------------------------------------------------------- fuzz: any argument → KinecalError
_junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 40),
    st.sampled_from([2**64, 10**400, float("nan"), float("inf"), -1.5, 0.5]),
    st.text(max_size=3),
    st.lists(st.integers(-2, 40), max_size=5),
    st.lists(st.booleans(), max_size=31),
    hnp.arrays(
        st.sampled_from([np.float64, np.int64, np.bool_, np.complex128]),
        hnp.array_shapes(min_dims=0, max_dims=3, max_side=6),
    ),
)
_POOL = design.Pool.from_rows(_ROWS, joints=np.random.default_rng(1).uniform(-2, 2, (30, 2)), groups=[0, 1, 2] * 10)
_CALLS: dict[str, Any] = {
    "from_rows": lambda a, b: design.Pool.from_rows(a, block_rows=b),
    "from_rows_opts": lambda a, b: design.Pool.from_rows(_ROWS, groups=a, must_include=b),
    "from_rows_scaling": lambda a, b: design.Pool.from_rows(_ROWS, scaling=a, filter=b),
    "pool_robot": lambda a, b: design.Pool(kinecal.Robot.load("kuka_kr6_r700_sixx"), a, sigma=b),
    "indices": lambda a, b: design.indices(_POOL, a),
    "detmax": lambda a, b: design.detmax(_POOL, a, per_group=b),
    "detmax_opts": lambda a, b: design.detmax(_POOL, 6, min_distance=a, starts=b, max_excursion=b),
    "detmax_index": lambda a, b: design.detmax(_POOL, 6, index=a, must_include=b, seed=b),
    "random_selection": lambda a, b: design.random_selection(_POOL, a, per_group=b, min_distance=b),
    "random_indices": lambda a, b: design.random_indices(_POOL, 6, a, seed=b),
}


@settings(
    max_examples=int(os.environ.get("KINECAL_FUZZ_EXAMPLES", "60")) * 3,
    suppress_health_check=[HealthCheck.too_slow],
    deadline=None,
)
@given(which=st.sampled_from(sorted(_CALLS)), a=_junk, b=_junk)
def test_fuzz_design_api(which: str, a: object, b: object) -> None:
    try:
        out = _CALLS[which](a, b)
    except (KinecalError, MemoryError):
        return
    if isinstance(out, design.Selection):
        assert np.isfinite(out.indices.O1) and len(set(out.selected.tolist())) == len(out)
        assert out.indices.O1 == pytest.approx(design.indices(_POOL, out.selected).O1, rel=1e-12)
    elif isinstance(out, design.Indices):
        assert out.O1 >= 0 and out.singular_values.shape == (6,)
