"""The one figure helper and the one Study protocol the CLI presents every study through."""

from __future__ import annotations

import pytest

from pusupu.canvas import new_figure, save_png
from pusupu.studies.claim_map import ClaimMapStudy
from pusupu.studies.comparison import ControllerComparison
from pusupu.studies.dynamics_check import DynamicsCheck
from pusupu.studies.identification import IdentificationStudy, PartitionSearch
from pusupu.studies.robot_info import RobotInfo
from pusupu.studies.smith import DelayStudy, SmithStudy
from pusupu.studies.study import Study
from pusupu.studies.workspace import WorkspaceStudy

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Tolerance on a subplot edge [fraction of the figure].
EDGE_TOL = 1e-12


def test_margins_in_inches_are_kept_from_the_edges():
    """Margins given in inches land that many inches from each edge, whatever the size."""
    w, h = 8.0, 5.0
    fig = new_figure((w, h), margins=(0.8, 0.4, 0.5, 1.0), wspace=0.3)
    sp = fig.subplotpars
    assert sp.left * w == pytest.approx(0.8, abs=EDGE_TOL)
    assert (1 - sp.right) * w == pytest.approx(0.4, abs=EDGE_TOL)
    assert (1 - sp.top) * h == pytest.approx(0.5, abs=EDGE_TOL)
    assert sp.bottom * h == pytest.approx(1.0, abs=EDGE_TOL)
    assert sp.wspace == 0.3
    assert fig.canvas.get_renderer() is not None  # its own Agg canvas, no pyplot


def test_save_png_writes_a_png_under_a_png_name(tmp_path):
    """save_png replaces another suffix by .png and writes PNG bytes at the asked DPI."""
    fig = new_figure((2.0, 1.0), layout="constrained")
    fig.add_subplot().plot([0, 1], [1, 0])
    path = save_png(fig, tmp_path / "f.svg", dpi=50)
    assert path == tmp_path / "f.png" and not (tmp_path / "f.svg").exists()
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    from matplotlib.image import imread

    assert imread(path).shape[:2] == (50, 100)


@pytest.mark.parametrize("cls", [RobotInfo, DynamicsCheck, IdentificationStudy, PartitionSearch,
                                 ControllerComparison, DelayStudy, SmithStudy, WorkspaceStudy,
                                 ClaimMapStudy])
def test_every_study_result_is_a_study(cls):
    """Each result the CLI or the report presents offers to_dict() and table()."""
    assert issubclass(cls, Study)
