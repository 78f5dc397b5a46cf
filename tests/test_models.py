"""Which error model do the data support (issue 10): k-fold comparison of candidate parameter sets on the same folds,
the simplest model within one standard error of the best recommended."""

from __future__ import annotations

import numpy as np
import pytest

import kinecal
from kinecal import DataError, demo
from kinecal.cli import main
from kinecal.simulate import simulate_positions

GEOMETRIC_PLUS_GAINS = ["j2.gain", "j3.gain", "j5.gain"]


@pytest.fixture(scope="module")
def robots() -> tuple[kinecal.Robot, kinecal.Robot]:
    return demo.robots()


def _models(nominal: kinecal.Robot) -> dict[str, list[str]]:
    return {"geometric": list(nominal.identify), "geometric + gains": [*nominal.identify, *GEOMETRIC_PLUS_GAINS]}


def test_the_model_with_the_true_error_terms_is_recommended(robots) -> None:
    nominal, truth = robots
    # gear ratios off by 5e-4 (0.5 mrad per rad of travel): a term the geometric model cannot absorb
    geared = truth.with_parameters({"j2.gain": 1.0005, "j3.gain": 0.9995, "j5.gain": 1.0005})
    data = simulate_positions(geared, 120, seed=11)
    c = kinecal.compare_models(nominal, data, _models(nominal), k=5, sigma=10e-6)
    geo, gains = c.model("geometric"), c.model("geometric + gains")
    assert c.best == "geometric + gains" and c.recommended == "geometric + gains"
    assert gains.heldout_rms < 0.5 * geo.heldout_rms
    assert gains.added == tuple(GEOMETRIC_PLUS_GAINS) and gains.rank == gains.n_parameters
    assert len(geo.fold_rms) == 5 and "recommended (*): geometric + gains" in c.summary()


def test_without_them_in_the_truth_the_simpler_model_is_recommended(robots) -> None:
    nominal, truth = robots
    data = simulate_positions(truth, 120, seed=12)
    c = kinecal.compare_models(nominal, data, _models(nominal), k=5, sigma=10e-6)
    assert c.recommended == "geometric"
    # the extra terms buy nothing beyond the noise: within a few per cent
    assert c.model("geometric + gains").heldout_rms > 0.95 * c.model("geometric").heldout_rms


def test_outliers_are_listed_not_dropped(robots) -> None:
    nominal, truth = robots
    data = simulate_positions(truth, 100, seed=13)
    bad = data.points.copy()
    bad[[7, 42]] += 5e-3
    data = kinecal.Measurements("position", data.joints, bad)
    c = kinecal.compare_models(nominal, data, {"geometric": list(nominal.identify)}, k=4, sigma=10e-6)
    assert set(c.outliers) >= {7, 42}
    assert "suspected gross errors" in c.summary() and c.to_dict()["outliers"] == list(c.outliers)


def test_bad_candidates_are_named(robots) -> None:
    nominal, truth = robots
    data = simulate_positions(truth, 40, seed=14)
    with pytest.raises(kinecal.UnknownParameterError, match="candidate model 'mine'"):
        kinecal.compare_models(nominal, data, {"mine": ["j9.zz"]})
    with pytest.raises(DataError, match="`free` is set by each candidate"):
        kinecal.compare_models(nominal, data, free=["j2.a"])
    with pytest.raises(DataError, match="`models` is empty"):
        kinecal.compare_models(nominal, data, {})
    with pytest.raises(DataError, match="`k`"):
        kinecal.compare_models(nominal, data, k=1)


def test_cli_compare(data_dir, capsys) -> None:
    robot = str(data_dir / "examples/kr6_tracker_robot.toml")
    data = str(data_dir / "examples/kr6_tracker_ident.csv")
    assert main(["calibrate", robot, data, "--compare", "4", "--free", "j*.a", "base.*", "tool.*"]) in (0, 1)
    out = capsys.readouterr().out
    assert "model comparison (4-fold" in out and "recommended (*):" in out
    assert "not fitted: the data determine only" in out  # the --free set here is not identifiable
    assert main(["calibrate", robot, data, "--compare", "3", "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    assert doc["model_comparison"]["recommended"] == "geometric" and doc["model_comparison"]["k"] == 3
    assert np.isfinite(doc["model_comparison"]["models"][0]["heldout_rms"])


def test_compliance_in_the_truth_is_found_and_absent_compliance_is_not(robots) -> None:
    """Default candidates on a KR6 with Icli 2020 Table 3.3 masses: with the Table 5.1 compliances in the truth the
    model with compliance is recommended; with none, the geometric one. j1.c (axis 1 parallel to gravity) is never a
    candidate: it cannot affect position data."""
    nominal, truth = robots
    c = np.radians(np.array([2.987, -3.238, -8.723, -25.489, -28.161]) * 1e-3)  # deg/(N·m) → rad/(N·m)
    compliant = truth.with_parameters({f"j{j}.c": v for j, v in zip(range(2, 7), c, strict=True)})
    data = simulate_positions(compliant, 120, seed=21)
    models = kinecal.stats.default_models(nominal, data)
    assert list(models) == [
        "geometric",
        "geometric + compliance",
        "geometric + compliance + backlash",
        "geometric + compliance + backlash + periodic",
    ]
    periodic = [n for n in models["geometric + compliance + backlash + periodic"] if ".h" in n]
    assert periodic == [f"j{j}.h{h}{t}" for j in range(1, 7) for h in (1, 2) for t in "sc"]
    assert "j1.c" not in models["geometric + compliance"]
    found = kinecal.compare_models(nominal, data, k=5, sigma=10e-6)
    assert found.recommended == "geometric + compliance", found.summary()
    assert found.model("geometric + compliance").heldout_rms < 0.5 * found.model("geometric").heldout_rms
    none = kinecal.compare_models(nominal, simulate_positions(truth, 120, seed=22), k=5, sigma=10e-6)
    assert none.recommended == "geometric", none.summary()


BACKLASH = {1: 2e-4, 2: -3e-4, 3: 1.5e-4, 4: 4e-4, 5: -2e-4, 6: 3e-4}  # rad


def test_backlash_in_the_truth_is_found_and_absent_backlash_is_not(robots) -> None:
    """Default candidates, KR6 with backlash 0.15–0.4 mrad on every joint in the truth (motion order recorded, 20 µm
    tracker noise): a model with backlash is recommended and it is far better held out; without backlash in the truth
    (the test above's data kind) the geometric model is recommended."""
    nominal, truth = robots
    data = simulate_positions(truth.with_backlash(values=BACKLASH), 120, seed=31, noise=20e-6)
    found = kinecal.compare_models(nominal, data, k=5, sigma=20e-6)
    assert "backlash" in found.recommended and "periodic" not in found.recommended, found.summary()
    rec = found.model(found.recommended)
    assert rec.heldout_rms < 0.25 * found.model("geometric").heldout_rms, found.summary()
    assert {f"j{j}.b" for j in range(1, 7)} <= set(rec.free)
    none = kinecal.compare_models(nominal, simulate_positions(truth, 120, seed=32, noise=20e-6), k=5, sigma=20e-6)
    assert none.recommended == "geometric", none.summary()


def test_periodic_errors_in_the_truth_are_found(robots) -> None:
    """Periodic errors (once and twice per turn, 0.2–0.4 mrad) in the truth: the recommended model has them."""
    nominal, truth = robots
    periodic = truth.with_periodic_errors((1, 2)).with_parameters(
        {"j1.h1c": 3e-4, "j2.h1s": 4e-4, "j3.h2c": -3e-4, "j5.h2s": 2e-4}
    )
    data = simulate_positions(periodic, 120, seed=33, noise=20e-6)
    found = kinecal.compare_models(nominal, data, k=5, sigma=20e-6)
    assert "periodic" in found.recommended, found.summary()
    assert found.model(found.recommended).heldout_rms < 0.5 * found.model("geometric").heldout_rms
