"""The redundancy study: all-position control fights assembly errors, the hybrid schemes do not."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pusupu.errors import InputError
from pusupu.simulation import SimulationSettings
from pusupu.studies.redundancy import fit_line, redundancy_study

SIZES = (0.0, 0.1e-3, 0.3e-3)


@pytest.fixture(scope="module")
def study(robot):
    return redundancy_study(robot, SimulationSettings(duration=1.0), sizes=SIZES, seeds=(0,),
                            compliance=(False,))


def test_position_control_fights_and_the_hybrid_does_not(study):
    """At 0.3 mm all-position control holds far more internal force than the other three."""
    late = {c: study.mean(c, False, "internal_late") for c in study.controllers}
    assert all(late[c][0] < 5.0 for c in study.controllers)
    assert late["position"][-1] > 50 * late["force-pi"][-1]
    assert late["position"][-1] > 20 * late["internal-force"][-1]
    assert late["position"][-1] > 2 * late["position"][1] > 0  # grows with the misfit


def test_position_peak_is_about_linear_in_the_error(study):
    """The fit of the peak internal force on the size: positive slope, R^2 close to 1."""
    fit = study.fits[("position", False)]
    assert fit.slope > 1e6  # > 1 kN per mm
    assert fit.r2 > 0.95


def test_every_run_is_recorded_and_serialisable(study):
    """One run per controller and size (one seed); to_dict is strict JSON; the table has rows."""
    assert len(study.runs) == len(study.controllers) * len(SIZES)
    assert all(r.completed for r in study.runs)
    data = json.loads(json.dumps(study.to_dict(), allow_nan=False))
    assert set(data["fits"]) == {f"{c}/rigid" for c in study.controllers}
    assert data["sizes_m"] == list(SIZES) and data["duration_s"] == 1.0
    rows = study.table().splitlines()
    assert len(rows) == 2 + 4 * len(study.controllers)


def test_fit_line_by_hand():
    """fit_line recovers an exact line (R^2 = 1) and gives NaN R^2 for constant values."""
    x = np.array([0.0, 1.0, 2.0, 4.0])
    f = fit_line(x, 3.0 * x + 2.0)
    assert f.slope == pytest.approx(3.0) and f.intercept == pytest.approx(2.0)
    assert f.r2 == pytest.approx(1.0)
    assert math.isnan(fit_line(x, np.full(4, 5.0)).r2)
    assert math.isnan(fit_line(x[:1], x[:1]).slope)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"sizes": (-1e-3,)}, "sizes"),
    ({"controllers": ()}, "must not be empty"),
    ({"workers": 0}, "workers"),
    ({"seeds": (), "sizes": (1e-4,)}, "seed"),
])
def test_bad_grids_are_named(robot, kwargs, match):
    """An invalid grid is refused before any run, naming what is wrong."""
    with pytest.raises(InputError, match=match):
        redundancy_study(robot, **kwargs)


def test_figure_is_readable(study):
    """The study's figure fits the page and its texts overlap nothing."""
    from readability import readability_problems

    from pusupu.report.redundancy_plots import draw_redundancy

    assert not readability_problems(draw_redundancy(study), "redundancy")


def test_command_json_and_bad_options(capsys, tmp_path):
    """`pusupu redundancy --quick --json` prints the study; bad options exit 2, named."""
    from pusupu.cli import main

    args = ["redundancy", "--quick", "--duration", "0.3", "--controllers", "force-pi,position",
            "--sizes", "0,0.3"]
    assert main([*args, "--json", "--out", str(tmp_path / "r")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controllers"] == ["force-pi", "position"] and out["sizes_m"] == [0.0, 3e-4]
    assert (tmp_path / "r" / "redundancy_internal_force.png").is_file()
    assert main(["redundancy", "--sizes", "-1"]) == 2
    assert "sizes" in capsys.readouterr().err
    assert main(["redundancy", "--controllers", "bogus"]) == 2
    assert "controllers" in capsys.readouterr().err
