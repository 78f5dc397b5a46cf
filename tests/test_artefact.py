"""kinecal.artefact and `kinecal artefact`: the datum-ball calibration of Icli 2020 in simulation, end to end
(probe configurations → touches → identification → validation → compensation), checked against the true robot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinecal import DataError, artefact
from kinecal.cli import main


@pytest.fixture(scope="module")
def report() -> artefact.ArtefactReport:
    return artefact.run()


def test_touches_put_the_true_probe_on_the_balls(report: artefact.ArtefactReport) -> None:
    _, truth = artefact.robots()
    t = report.touches
    assert t.kind == "target" and len(t) == 80 and t.targets is not None
    assert {name: t.targets.count(name) for name in artefact.BALLS} == dict.fromkeys(artefact.BALLS, 20)
    np.testing.assert_array_equal(t.points, [artefact.BALLS[k] for k in t.targets])
    # ≤ 3 µm touch offset plus 5 µrad joint noise (a few µm at the probe)
    miss = np.linalg.norm(truth.positions(t.joints) - t.points, axis=1)
    assert miss.max() < 30e-6 and miss.mean() > 1e-7
    # 20 distinct tool directions per ball
    z = truth.fk(t.joints)[:, :3, 2]
    for name in artefact.BALLS:
        rows = [i for i, k in enumerate(t.targets) if k == name]
        assert len({tuple(np.round(z[i], 6)) for i in rows}) == 20


def test_identification_validation_and_compensation(report: artefact.ArtefactReport) -> None:
    """Icli 2020 Table 5.2 reports 2.423 → 0.326 mm (mean) on the real cell; in simulation, without the unmodelled
    effects of the cell (thermal, tracker), the identified model is better by far. The true robot sags under gravity
    (Table 5.1 compliances, 6 kg): the 31-parameter model recovers c2…c6 within three standard errors, the 26
    geometric parameters alone cannot follow the sag."""
    cal = report.calibration
    assert report.compliance and cal.success and len(cal.free) == 31
    names = cal.parameter_names
    for k, c in artefact.TABLE_5_1_COMPLIANCE.items():
        i = names.index(k)
        truth = np.deg2rad(c * 1e-3)
        assert abs(cal.x[i] - truth) < 3 * cal.std[i], (k, cal.x[i], truth, cal.std[i])
    before, after = report.validation_nominal, report.validation_identified
    assert 1e-3 < before.mean < 8e-3 and before.max > before.mean
    assert after.mean < 3e-5 and after.max < 1e-4
    geometric = report.validation_geometric
    assert geometric is not None and geometric.mean > 50 * after.mean and geometric.mean > 1e-3
    assert report.compensated == report.n_targets == 200 and report.n_validation == 500
    assert report.compensation_without.mean > 1e-3
    assert report.compensation_with.mean < 3e-5 and report.compensation_with.max < 1e-4
    summary = report.summary()
    assert "Table 5.2" in summary and "joint compliances" in summary and "26 geometric parameters only" in summary


def test_geometric_only_simulation() -> None:
    r = artefact.run(compliance=False, n_validation=200, n_targets=50)
    assert not r.compliance and r.validation_geometric is None and len(r.calibration.free) == 26
    assert not any(n.endswith(".c") for n in r.calibration.free)
    assert r.validation_nominal.mean > 1e-3 and r.validation_identified.mean < 3e-5
    assert r.compensated == 50 and r.compensation_with.max < 1e-4
    assert "geometry only" in r.summary()
    with pytest.raises(DataError, match="compliance"):
        artefact.run(compliance="no")  # type: ignore[arg-type]


def test_cli_artefact(tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    assert (
        main(["artefact", "--per-ball", "12", "--validation", "50", "--targets", "20", "--json", "-o", str(out)]) == 0
    )
    j = json.loads(capsys.readouterr().out)
    assert j["touches"] == 48 and j["compensation_mm"]["compensated"] == 20 and j["compliance"] is True
    assert j["identified"] == 31 and j["validation_mm"]["geometric"]["mean"] > j["validation_mm"]["identified"]["mean"]
    assert j["validation_mm"]["identified"]["mean"] < j["validation_mm"]["nominal"]["mean"] / 10
    assert json.loads(out.read_text())["robot"] is not None
    with pytest.raises(DataError, match="per_ball"):
        artefact.simulate_touches(*artefact.robots(), per_ball=0)
    assert main(["artefact", "--per-ball", "0"]) == 2
    assert main(["artefact", "--geometric", "--per-ball", "10", "--validation", "20", "--targets", "10", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    assert j["compliance"] is False and j["identified"] == 26 and j["validation_mm"]["geometric"] is None
