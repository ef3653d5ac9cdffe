"""The report's section "Which explanation survives", from a finished calibration's folder.

A calibration (``pusupu calibrate examples/calibration.toml``) takes minutes to hours, far more
than the reproduction's budget, so the reproduction does not run one: ``pusupu reproduce
--calibration DIR`` takes the folder of one that finished (its ``calibration.json`` and
``calibration.png``) and the section shows its table, conclusion, figure and positive control;
without it the section says how to produce one.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..errors import InputError
from .figures import FIGURE_FILES, alt_text, caption

#: The section's title (numbered in the report).
TITLE = "10. Which explanation of Table 1 survives"


def read_calibration(folder: str | Path) -> dict:
    """The ``calibration.json`` of a finished calibration's folder.

    Raises:
        InputError: No such folder or file, or a file that is not a calibration's (named).
    """
    path = Path(folder) / "calibration.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"--calibration: cannot read {path} ({exc.strerror or exc}); give the "
                         f"folder of a finished 'pusupu calibrate' run") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"--calibration: {path} is not JSON ({exc})") from None
    missing = [k for k in ("fits", "table_md", "branch_table_md", "conclusion",
                           "control_table_md", "wall_s")
               if not isinstance(data, dict) or k not in data]
    if missing:
        raise InputError(f"--calibration: {path} is not a calibration's result (no {missing}; "
                         f"rerun 'pusupu calibrate' with this version)")
    return data


def calibration_section(folder: str | Path | None, out: Path) -> tuple[str, str]:
    """The section's title and text; copies the calibration's figure into ``out``.

    Args:
        folder: A finished calibration's folder, or ``None``.
        out: The report's folder.

    Raises:
        InputError: ``folder`` holds no calibration result (:func:`read_calibration`).
    """
    if folder is None:
        return (TITLE, "Not run by this reproduction (it takes minutes to hours): `pusupu "
                "calibrate examples/calibration.toml --workers 2`, then `pusupu reproduce "
                "--calibration DIR` with its folder puts its table and figure here. Each "
                "hypothesis of the paper's reversed Table 1 (sensor bias and gain, plant "
                "masses, friction, a cold start, force-gain units, assembly errors, the path's "
                "speed) is fitted to the paper's twelve E values subject to Fig. 12; "
                "docs/calibration.md has the findings of our run.")
    data = read_calibration(folder)
    png = Path(folder) / FIGURE_FILES["calibration"]
    image = ""
    if png.exists():
        shutil.copyfile(png, out / png.name)
        image = (f"\n\n![{alt_text(png)}]({png.name})\n[[F:{png.stem}]] "
                 f"*{caption(png)}*")
    return (TITLE,
            f"The calibration `{data.get('name', '?')}` (run separately, its last run "
            f"{data['wall_s']:.0f} s, folder `{Path(folder).name}`) fitted each hypothesis to "
            "the paper's twelve E values "
            "(distance: the RMS over them of ln(E_ours / E_paper); Fig. 12's 1.5 mm slider "
            "bound as a penalty), with a deterministic batch search on Dask, and profiled each "
            "parameter (identified: fewer than half of its profile within 0.1 of the best, "
            "and no searched point a quarter of a range away as good: \"another basin\").\n\n"
            f"{data['table_md']}\n\n**{data['conclusion']}**\n\nEach row's best E per "
            f"branch beside the paper's:\n\n{data['branch_table_md']}\n\n"
            "Positive control, the paper's own rationale (the pose carries information the "
            "branch-6 force loop lacks):\n\n" + data["control_table_md"] + image)
