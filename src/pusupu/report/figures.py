"""The figure files of each study: one source for their names and captions (CLI and report)."""

from __future__ import annotations

from pathlib import Path

from ..simulation import SimulationResult
from ..studies.claim_map import ClaimMapStudy
from ..studies.comparison import CONTROLLER_LABELS, CONTROLLERS, ControllerComparison
from ..studies.identification import IdentificationStudy
from ..studies.redundancy import RedundancyStudy
from ..studies.smith import SmithStudy
from ..studies.workspace import WorkspaceStudy
from . import claim_plots, delay_plots, plots, redundancy_plots, workspace_plots

#: The name of each controller's mean absolute force error (the paper's, the glossary's).
ERROR_NAMES = {"fuzzy-pi": "E_T", "force-pi": "E_P"}
#: File name of each figure, keyed by the paper figure it is the analogue of.
FIGURE_FILES = {
    "fig7": "fig7_trajectory.png",
    "fig9": "fig9_identification.png",
    "fig9_test": "fig9_identification_test.png",
    "fig10": "fig10_forces.png",
    "fig11": "fig11_force_error.png",
    "fig12": "fig12_sliders.png",
    "fig13": "fig13_delay.png",
    "fig14": "fig14_smith.png",
    "internal_delay": "internal_force_delay.png",
    "fig14_literal": "fig14_paper_literal.png",
    "delay_limit": "delay_stability_limit.png",
    "delay_compensators": "delay_compensators.png",
    "run_forces": "forces.png",
    "run_force_error": "force_error.png",
    "run_sliders": "sliders.png",
    "workspace_slices": "workspace_slices.png",
    "workspace_maps": "workspace_maps.png",
    "workspace_volume": "workspace_volume.png",
    "claim_map": "claim_map.png",
    "redundancy": "redundancy_internal_force.png",
    "calibration": "calibration.png",
}
#: The caption of each figure in the report (what it shows and how to read it).
FIGURE_CAPTIONS = {
    "fig7": "Analogue of the paper's Fig. 7. The desired (reference) trajectory every run follows:"
            " the five pose components against time and the platform centre's path, rest to rest.",
    "fig9": "Analogue of the paper's Fig. 9, on the training path. The T–S models (blue) against "
            "the Kane forces (dashed) on the reference trajectory, which is part of the training "
            "set; the thin panels are the error, model minus theory.",
    "fig9_test": "The paper's Fig. 9 on held-out data. The same models on a test trajectory, never"
                 " used to fit or to choose anything: the honest error of the identification.",
    "fig10": "Analogue of the paper's Fig. 10. The actual driving force of both controllers "
             "against the theoretical force (dashed), one panel per branch; branch 6 is force "
             "controlled, branches 1-5 position controlled.",
    "fig11": "Analogue of the paper's Fig. 11. The driving-force error, actual minus theory; each "
             "panel's coloured numbers are the runs' mean absolute errors E_P and E_T (as in the "
             "paper's Table 1).",
    "fig12": "Analogue of the paper's Fig. 12. The slider positions of the five position branches "
             "against their references (dotted), and their errors.",
    "fig13": "Analogue of the paper's Fig. 13. Driving forces with the transport delay in branch 6"
             " and no predictor: panels (a)-(f) with the delay line holding the static command, "
             "beside the undelayed run (grey); panel (g) the start-up with the line starting at "
             "zero, on its own axis (its spike would otherwise set every scale).",
    "fig14": "Analogue of the paper's Fig. 14, drawn as Fig. 13. The same delay with the Smith "
             "predictor: compare panels (a)-(f) with the figure above to see what it changes. "
             "Panel (g) is nearly the figure above's: dead time cannot be predicted away, so "
             "the start-up transient of a line starting at zero stays.",
    "internal_delay": "No paper figure. The internal-force component n^T F of each delay scenario,"
                      " the delay line holding the static command (its title says which); the "
                      "theoretical forces have none (zero).",
    "fig14_literal": "The paper's Fig. 14 read literally. Eq. (47) is the transfer to the "
                     "predictor-augmented feedback y_fb (red), the signal the PI sees, not to the "
                     "plant's force (blue), which still arrives tau late; the right panels show "
                     "which of the two is \"the same as\" the undelayed run, per controller. "
                     "For force-PI y_fb is the undelayed force; fuzzy-PI feeds back the T–S "
                     "estimate, so its y_fb is no force of the plant at all.",
    "delay_limit": "No paper figure. Force-PI's integral-gain sweep at the delay: the linear "
                   "loop's phase margin (a) and the simulated error growth after a force step "
                   "(b), with the predicted and the simulated stability limits.",
    "delay_compensators": "No paper figure. Force-PI above its stability limit through the "
                          "delay: branch 6's error after a force step with each compensator, "
                          "the settling band shaded; the legend gives each settling time.",
    "run_forces": "Actual against theoretical driving forces.",
    "run_force_error": "Driving-force error, actual minus theory.",
    "run_sliders": "Slider positions and their errors.",
    "workspace_slices": "Workspace slices: cond(J_H) (length-consistent) inside the workspace, the"
                        " binding limit outside, the paper's literal layout outlined in red, the "
                        "reference trajectory in black.",
    "workspace_maps": "Conditioning, singularity distance, forces and internal-force range on the "
                      "home-height slice.",
    "workspace_volume": "The constant-orientation workspace in 3-D and its cross-section area "
                        "against height, ours beside the literal layout.",
    "claim_map": "No paper figure. Where the paper's claim holds, on the fixed slice: in how many "
                 "of the six branches fuzzy-PI has the smaller force error at each point (green, "
                 "6/6: the paper's Table 1 claim), and the mean improvement (E_P - E_T) / E_P. "
                 "The key under the map defines its short labels.",
    "redundancy": "No paper figure: why redundant actuation needs force control. Internal force "
                  "|n^T F| against the size of random assembly errors of the plant, per controller"
                  " (filled: held at the end, mean of the last tenth; open: peak, start-up "
                  "included), drives saturating at their current limit; rigid and compliant "
                  "transmissions. All-position control grows with the misfit; the hybrid schemes "
                  "stay at their force loop's error.",
    "calibration": "No paper figure: which explanation of Table 1 survives. (a) Each "
                   "hypothesis's best distance to the paper's twelve E values (RMS of ln "
                   "E/E_paper; green: the paper's pattern reproduced; hatched: Fig. 12's 1.5 mm "
                   "broken). (b) The paper's E values and the closest fit's. (c) Each "
                   "parameter's profile: the objective along it, the others at the best point; "
                   "a parameter is identified where its profile rises above the dotted line "
                   "over most of its range",
}
#: What each figure shows, for a reader who cannot see it (the image's alt text).
FIGURE_ALT = {
    "fig7": "Five plots of the reference pose components x, y, z, alpha, beta against time, "
            "and the platform centre's path in space",
    "fig9": "Six panels, one per branch, of the T–S model force over the Kane force against "
            "time on the training path, each with a thin panel of their difference",
    "fig9_test": "The same six panels of model and Kane force on a held-out test trajectory",
    "fig10": "Six panels, one per branch, of the actual driving force of fuzzy-PI and force-PI "
             "against the theoretical force over time",
    "fig11": "Six panels of the driving-force error, actual minus theory, of both controllers "
             "over time, with each run's mean absolute error",
    "fig12": "Slider positions of branches 1 to 5 against their references over time, and "
             "their position errors",
    "fig13": "Six panels of driving force over time with a 0.2 s delay in branch 6 and no "
             "predictor, the delay line holding, and a wide panel of the start-up force errors "
             "with the line starting at zero",
    "fig14": "The same seven panels with the delay and the Smith predictor",
    "internal_delay": "Internal force n^T F against time for each delay scenario",
    "fig14_literal": "Per controller, branch-6 force over time: the PI's predictor-augmented "
                     "feedback, the plant's delayed force, the undelayed run and the theory, "
                     "and their differences from the undelayed run",
    "delay_limit": "Phase margin and simulated error growth against the integral gain, with "
                   "vertical lines at the predicted and simulated limits",
    "delay_compensators": "Branch-6 force error after a 20 N step against time, one curve per "
                          "compensator, in two panels: nominal and mismatched models",
    "run_forces": "Six panels of the actual against the theoretical driving force over time",
    "run_force_error": "Six panels of the driving-force error over time",
    "run_sliders": "Slider positions against their references over time, and their errors",
    "workspace_slices": "Five heat maps of the condition number over workspace slices, the "
                        "excluded cells coloured by their binding limit, the literal layout "
                        "outlined in red",
    "workspace_maps": "Six heat maps on the home-height slice: condition number, singularity "
                      "distance, static and peak forces, internal-force range, joint "
                      "articulation",
    "workspace_volume": "The constant-orientation workspace drawn in 3-D and its cross-section "
                        "area against height, for our layout and the literal one",
    "claim_map": "Heat map of the branches, out of six, where fuzzy-PI has the smaller error "
                 "at each claim-map point, with the mean improvement in each cell",
    "redundancy": "Internal force against assembly-error size for each controller, rigid and "
                  "compliant transmissions",
    "calibration": "Three panels: each hypothesis's best residual as a bar, the paper's twelve "
                   "E values against the closest fit's, and each parameter's residual profile",
}
#: The files each figure function writes (checked against an output folder before a run).
TRAJECTORY_FIGURES = (FIGURE_FILES["fig7"],)
IDENTIFICATION_FIGURES = (FIGURE_FILES["fig9"], FIGURE_FILES["fig9_test"])
COMPARISON_FIGURES = tuple(FIGURE_FILES[k] for k in ("fig10", "fig11", "fig12"))
SMITH_FIGURES = tuple(FIGURE_FILES[k] for k in ("fig13", "fig14", "internal_delay",
                                                "fig14_literal", "delay_limit",
                                                "delay_compensators"))
RUN_FIGURES = tuple(FIGURE_FILES[k] for k in ("run_forces", "run_force_error", "run_sliders"))
WORKSPACE_FIGURES = tuple(FIGURE_FILES[k] for k in ("workspace_slices", "workspace_maps",
                                                    "workspace_volume"))
CLAIM_FIGURES = (FIGURE_FILES["claim_map"],)
REDUNDANCY_FIGURES = (FIGURE_FILES["redundancy"],)


def caption(path: Path | str) -> str:
    """The caption of a figure file of :data:`FIGURE_FILES` (its stem when it has none)."""
    name = Path(path).name
    for key, file in FIGURE_FILES.items():
        if file == name:
            return FIGURE_CAPTIONS[key]
    return Path(path).stem


def alt_text(path: Path | str) -> str:
    """What the figure file ``path`` of :data:`FIGURE_FILES` shows (its alt text)."""
    name = Path(path).name
    for key, file in FIGURE_FILES.items():
        if file == name:
            return FIGURE_ALT[key]
    return f"Figure {Path(path).stem.replace('_', ' ')}"


def trajectory_figures(study: IdentificationStudy, out: Path) -> list[Path]:
    """Fig. 7: the reference trajectory's pose components and path (the study's samples)."""
    tr = study.reference
    return [plots.trajectory_figure(tr.t, tr.poses, out / FIGURE_FILES["fig7"])]


def identification_figures(study: IdentificationStudy, out: Path) -> list[Path]:
    """Fig. 9: the T–S models against the Kane forces, on the training path and held out.

    The reference is the part of the training set the controllers run (the paper's Fig. 9
    shows its training trajectory); the second figure is the test set's first trajectory,
    never used for a fit or a choice.
    """
    tr = study.reference
    test = next(p for p in study.sets.test.parts if p.t is not None)
    return [plots.identification_figure(
                tr.t, tr.forces, study.models.predict(tr.poses), out / FIGURE_FILES["fig9"],
                title="T–S identification on the training path (reference trajectory; cf. "
                      "paper Fig. 9)"),
            plots.identification_figure(
                test.t, test.forces, study.models.predict(test.poses),
                out / FIGURE_FILES["fig9_test"],
                title=f"T–S identification on held-out data (test trajectory {test.name}, "
                      f"never fitted)")]


def comparison_figures(cmp: ControllerComparison, out: Path) -> list[Path]:
    """Figs. 10-12: forces and force errors of both controllers, sliders of the fuzzy-PI run."""
    order = [cmp.runs[c] for c in CONTROLLERS]
    labels = [CONTROLLER_LABELS[c] for c in CONTROLLERS]
    return [plots.forces_figure(order, out / FIGURE_FILES["fig10"], labels=labels,
                                title="Actual vs theoretical driving forces, both controllers "
                                      "(cf. paper Fig. 10)"),
            plots.force_error_figure(order, out / FIGURE_FILES["fig11"], labels=labels,
                                     error_names=[ERROR_NAMES[c] for c in CONTROLLERS]),
            plots.slider_figure(cmp.runs["fuzzy-pi"], out / FIGURE_FILES["fig12"])]


def smith_figures(study: SmithStudy, out: Path) -> list[Path]:
    """Figs. 13-14 redrawn, the internal force, and what else the study ran.

    Figs. 13 and 14 show the held-line runs per branch and, when the zero-line mode ran, its
    start-up on an axis of its own (:func:`~pusupu.report.delay_plots.draw_delay_forces`);
    then the paper-literal Fig. 14, the stability limit and the compensators when the study
    has them.
    """
    first = next(iter(study.scenarios.values()))
    held = study.scenarios.get("hold", first)
    zero = study.scenarios.get("zero")
    tau = f"{study.delay:g} s"
    figs = [delay_plots.delay_forces_figure(
                held.results[1], held.results[0], None if zero is None else zero.results[1],
                out / FIGURE_FILES["fig13"],
                f"Delay {tau} in branch 6, no predictor (cf. paper Fig. 13)"),
            delay_plots.delay_forces_figure(
                held.results[2], held.results[0], None if zero is None else zero.results[2],
                out / FIGURE_FILES["fig14"],
                f"Delay {tau} in branch 6 with the Smith predictor (cf. paper Fig. 14)"),
            plots.internal_force_figure(
                list(first.results), out / FIGURE_FILES["internal_delay"],
                labels=list(first.labels),
                title="Internal force $n^T F_{actual}$, delay line "
                      + ("holding the static command" if "hold" in study.scenarios else
                         "starting at 0") + " (delay / Smith study, Sect. 6.3)")]
    if study.paper_literal:
        figs.append(delay_plots.paper_literal_figure(
            study.paper_literal, out / FIGURE_FILES["fig14_literal"],
            f"Paper-literal Fig. 14: what Eq. (47) transfers, {tau} delay + Smith"))
    if study.limit is not None:
        figs.append(delay_plots.stability_limit_figure(study.limit,
                                                       out / FIGURE_FILES["delay_limit"]))
    if study.compensators is not None:
        figs.append(delay_plots.compensators_figure(study.compensators,
                                                    out / FIGURE_FILES["delay_compensators"]))
    return figs


def run_figures(result: SimulationResult, out: Path) -> list[Path]:
    """The forces, force errors and sliders of one run."""
    return [plots.forces_figure([result], out / FIGURE_FILES["run_forces"]),
            plots.force_error_figure([result], out / FIGURE_FILES["run_force_error"]),
            plots.slider_figure(result, out / FIGURE_FILES["run_sliders"])]


def workspace_figures(study: WorkspaceStudy, out: Path) -> list[Path]:
    """The workspace slices, the maps on the home slice, and the volume."""
    return [workspace_plots.workspace_slices_figure(study, out / FIGURE_FILES["workspace_slices"]),
            workspace_plots.workspace_maps_figure(study, out / FIGURE_FILES["workspace_maps"]),
            workspace_plots.workspace_volume_figure(study, out / FIGURE_FILES["workspace_volume"])]


def claim_figures(study: ClaimMapStudy, out: Path) -> list[Path]:
    """The claim map's heat map: branches where fuzzy-PI wins at each point of the slice."""
    return [claim_plots.claim_map_figure(study, out / FIGURE_FILES["claim_map"])]


def redundancy_figures(study: RedundancyStudy, out: Path) -> list[Path]:
    """Internal force against assembly-error size, per controller and transmission case."""
    return [redundancy_plots.redundancy_figure(study, out / FIGURE_FILES["redundancy"])]
