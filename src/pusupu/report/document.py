"""Write a :class:`~pusupu.studies.reproduction.Reproduction` as a report.

Files in the output folder: ``report.md`` and ``index.html`` (the same report, figures inlined),
``results.json`` (every number, and the run manifest), the figure PNGs, the T–S models, both
controllers' results and a standalone Meshcat animation of the fuzzy-PI run. Every number is the
run's own. The folder is written through :class:`pusupu.io.OutputFolder`: staged, then published
as a whole, so an interrupted run leaves the previous report as it was.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..description.urdf import robot_fingerprint
from ..io import OutputFolder
from ..simulation import PAPER_TABLE1, parity_fit
from ..studies.comparison import CONTROLLERS
from ..studies.identification_loop import LOOP_LABELS
from ..studies.reproduction import STAGES, Reproduction
from ..studies.smith import SmithStudy, passes_through_delay, robustness_table
from ..visualization import ExportInfo
from .calibration_section import calibration_section, read_calibration
from .figure_set import FigureJob, drawn
from .figures import (
    CLAIM_FIGURES,
    COMPARISON_FIGURES,
    FIGURE_FILES,
    IDENTIFICATION_FIGURES,
    REDUNDANCY_FIGURES,
    SMITH_FIGURES,
    TRAJECTORY_FIGURES,
    WORKSPACE_FIGURES,
    alt_text,
    caption,
)
from .render import doc_pages, heading_slug, link_docs, report_html, write_docs
from .stage_figures import ANIMATION_MAGNIFY, StageFigures, draw_animation

#: How to read Table 1's improvement columns (printed under it).
TABLE1_NOTE = ("Improvement = (E_P - E_T) / E_P: positive where fuzzy-PI has the smaller error, "
               "negative where it is worse (-100 % = twice the force-PI error); the paper's is "
               "its Q_P (Eq. (48)), all positive.")
#: The names used in every figure, table and sentence of the report (printed as its glossary).
GLOSSARY = (
    ("fuzzy-PI", "the paper's controller: branch 6 force-controlled by a PI whose feedback is "
                 "the T–S fuzzy model's estimate of the branch-6 force at the measured pose "
                 "(the paper's \"PI with T–S model feedback\")"),
    ("force-PI", "the paper's comparison: the same PI with the measured branch-6 force as "
                 "feedback (the paper's \"traditional PI\")"),
    ("E_T, E_P", "mean absolute driving-force error, actual minus theoretical, of one branch "
                 "over a run [N]: E_T with fuzzy-PI, E_P with force-PI (the paper's names)"),
    ("improvement", "(E_P - E_T) / E_P, signed: positive where fuzzy-PI has the smaller error "
                    "(the paper's Q_P, Eq. (48), is its absolute value)"),
    ("theoretical force", "Kane's minimum-norm driving forces u* for the desired motion "
                          "(Sect. 2); the feed-forward of both controllers"),
    ("n, internal force", "n spans the null space of the actuation map: forces along n move "
                          "nothing; the internal force is n^T F"),
    ("position, internal-force", "section 8's other controllers: all six branches "
                                 "position-servoed, and the same with a PI on the internal "
                                 "force n^T F applied only along n"),
    ("slider error", "the largest |slider position - reference| of branches 1-5"),
)
#: How the report names each simulated plant (``SimulationSettings.plant``).
_PLANT_NAMES = {"pinocchio": "Pinocchio plant", "minimal": "minimal-coordinate plant",
                "mujoco": "MuJoCo plant"}
#: Marks a figure or table number in the Markdown while it is put together (:func:`_number`).
_MARK = re.compile(r"\[\[(F|T|R):([\w.\-]+)\]\]")
#: The stages the report adds to the reproduction's.
REPORT_STAGES = ("animation", "report")
#: Every file of a report folder (``results.json`` holds the run manifest).
REPORT_FILES = ("report.md", "index.html", "results.json", "animation.html", "ts_models.npz",
                *(f"{c}.npz" for c in CONTROLLERS), *TRAJECTORY_FIGURES, *IDENTIFICATION_FIGURES,
                *COMPARISON_FIGURES, *SMITH_FIGURES, *WORKSPACE_FIGURES, *CLAIM_FIGURES,
                *REDUNDANCY_FIGURES, FIGURE_FILES["calibration"], *doc_pages())


def _images(paths: list[Path]) -> str:
    """Each figure as an image with its number and caption on the next line (a paragraph)."""
    return "\n\n".join(f"![{alt_text(p)}]({p.name})\n[[F:{p.stem}]] *{caption(p)}*"
                       for p in paths)


def _table(key: str, text: str, table: str) -> str:
    """A Markdown table with its number and caption on the line above."""
    return f"[[T:{key}]] {text}\n\n{table}"


def _ref(key: str) -> str:
    """A reference to the figure (by file stem) or table (by key) ``key``: "Table 3"."""
    return f"[[R:{key}]]"


def _number(md: str) -> str:
    """Number the figures and tables in order of appearance; resolve the references to them."""
    numbers: dict[str, str] = {}
    count = {"F": 0, "T": 0}
    for kind, key in ((m.group(1), m.group(2)) for m in _MARK.finditer(md)):
        if kind in count and key not in numbers:
            count[kind] += 1
            numbers[key] = f"{'Figure' if kind == 'F' else 'Table'} {count[kind]}"

    def sub(m: re.Match[str]) -> str:
        label = numbers[m.group(2)]
        return label if m.group(1) == "R" else f"**{label}.**"

    return _MARK.sub(sub, md)


def _anchor(title: str) -> str:
    """A link to the section ``title`` of the report."""
    return f"[section {title.split('.')[0]}](#{heading_slug(title)})"


def _sections(rep: Reproduction, out: Path) -> list[tuple[str, str]]:
    dyn = rep.dynamics
    ident = rep.identification
    cmp = rep.controllers
    smith = rep.smith
    rb = ident.models.rule_base
    ms = cmp.metrics
    fig_id = drawn(out, IDENTIFICATION_FIGURES)
    fig_cmp = drawn(out, COMPARISON_FIGURES)
    fig_smith = drawn(out, SMITH_FIGURES)
    hold, zero = smith.scenarios["hold"], smith.scenarios["zero"]
    check = smith.model_check
    mj = rep.mujoco
    mujoco_text = (
        "MuJoCo (an engine nobody here wrote) is not installed here (`pip install -e "
        "'.[mujoco]'`), so its cross-check did not run." if mj is None else
        f"MuJoCo {mj.mujoco_version} (an engine nobody here wrote), compiled from the same URDF "
        f"with the closures as connect equalities: its rigid closed-loop inverse dynamics gives "
        f"Kane's u* to {mj.id_force_error:.1e} N ({mj.id_rel_force_error:.1e} relative) on "
        f"{mj.id_samples} states, its mass matrix Pinocchio's to {mj.mass_matrix_error:.1e}; "
        f"the project's servos on the MuJoCo plant follow the project's own plant to "
        f"{1e3 * mj.loop_slider_error:.1e} mm (sliders) over {mj.loop_duration:g} s "
        f"({'within' if mj.ok else 'OUTSIDE'} the stated tolerances; docs/dynamics.md).")
    data = ident.sets.to_dict()
    err = ident.errors
    parts = {r: ", ".join(f"{p['name']} ({p['samples']})" for p in data[r])
             for r in ("train", "validation", "test")}
    return [
        ("1. Trajectory and theoretical forces",
         "Reference trajectory: 7 s, 1400 samples (the paper's m = 1400), rest to rest, all "
         "five DOF (see docs/assumptions.md). Kane's method (Sect. 2) against the Pinocchio "
         "closed-loop reference (null space of the loop Jacobian), on both trajectories and on "
         "seeded random states around home (" + _ref("dynamics") + "):\n\n"
         + _table("dynamics", "Kane's method against the Pinocchio closed-loop reference: "
                  "force range, largest relative difference and closure residual per set of "
                  "states.", dyn.table()) + "\n\n" + mujoco_text
         + "\n\n" + _images(drawn(out, TRAJECTORY_FIGURES))),
        ("2. T–S fuzzy identification (paper Fig. 9)",
         f"T–S model per branch (grid partition {tuple(rb.partitions)}, product t-norm, RLS "
         f"with alpha = 1e4, {ident.prior} prior), {rb.n_rules} rules stored, fitted in "
         f"{ident.fit_s:.3f} s. Three data sets, Kane forces at consistent rates and "
         f"accelerations (docs/identification.md):\n\n"
         f"* training: {parts['train']}; the training poses have rank "
         f"{ident.conditioning.rank} and condition number "
         f"{ident.conditioning.condition_number:.2f} (centred, standardised);\n"
         f"* validation (partition and prior chosen there): {parts['validation']};\n"
         f"* test (the reported held-out numbers, never used for a choice): "
         f"{parts['test']}.\n\n"
         "Baselines on the same data: an affine least-squares fit of each force on the pose, "
         "and the Kane force at rest F(q, 0, 0), the floor of any model that sees only the "
         "pose (its error is the part of the force due to the rates and accelerations). RMS "
         f"error per branch [N] in {_ref('identification')}:\n\n"
         + _table("identification", "RMS force error per branch [N] of the T–S models and "
                  "the two baselines, on each data set.", ident.table()) + "\n\n"
         f"On the test set the T–S models' mean branch RMSE is "
         f"{err['ts']['test'].mean_rmse:.3f} N, the affine fit's "
         f"{err['affine']['test'].mean_rmse:.3f} N (T–S gain "
         f"{100 * ident.gain_over_affine:.1f} %), the static floor "
         f"{err['static']['test'].mean_rmse:.3f} N. The fuzzy-PI controller's feedback "
         f"(Section 3) is branch 6 of these models: test RMSE "
         f"{err['ts']['test'].rmse[5]:.3f} N, {ident.reference_errors['ts'].rmse[5]:.3f} N on "
         "the reference path. Fig. 9 shows the models on the reference path (part of the "
         "training set), the figure after it on a held-out test trajectory; the paper shows "
         "Fig. 9 only (no numbers).\n\n"
         + _images(fig_id)),
        ("3. Force/position hybrid control (paper Figs. 10–12, Table 1)",
         f"Both controllers on the Pinocchio plant, 1 ms linearly implicit steps, "
         f"{cmp.runs['fuzzy-pi'].t[-1]:.1f} s. {_ref('table1')} is our Table 1 beside the "
         f"paper's:\n\n"
         + _table("table1", "The paper's Table 1, ours beside it: E_T (fuzzy-PI) and E_P "
                  "(force-PI) per branch, and the improvement.", cmp.table1.table())
         + f"\n\n{TABLE1_NOTE} In our simulation fuzzy-PI has the smaller "
         f"force error in {cmp.fuzzy_better} of 6 branches; the paper reports fuzzy-PI better "
         f"in all six (Q_P 40–72 %). Max slider error of branches 1–5: "
         f"{1e3 * ms['fuzzy-pi'].max_position_error:.3f} mm (fuzzy-PI), "
         f"{1e3 * ms['force-pi'].max_position_error:.3f} mm (force-PI); paper Fig. 12b: "
         f"below 1.5 mm. Discussion in docs/results.md.\n\n" + _images(fig_cmp)),
        ("4. Delay and Smith predictor (paper Figs. 13–14)",
         "Transport delay tau = 0.2 s in the branch-6 command (Fig. 8a), fuzzy-PI controller. "
         "Delay line holding the static command before t = 0 (the robot was at rest):\n\n"
         + _table("delay_hold", "Delay 0.2 s, the delay line holding the static command: "
                  "E per branch, peaks and slider error, with and without the predictor.",
                  hold.table())
         + "\n\nSame with the delay line starting at zero (Simulink's default, no "
         "branch-6 force for the first 0.2 s):\n\n"
         + _table("delay_zero", "Delay 0.2 s, the delay line starting at zero.", zero.table())
         + "\n\nRobustness of the predictor to its model's delay and gain, on a loop that "
         "passes through the delay only:\n\n"
         + _table("robustness", f"The Smith predictor with a wrong model delay or gain (delay "
                  f"line holding), {smith.robustness_controller} at the paper's gains.",
                  robustness_table(smith.robustness, smith.robustness_controller))
         + _delay_bites(smith)
         + f"\n\nThe predictor's branch-6 model (derived from "
         f"the actuator parameters) against a simulated 20 N step of the whole robot: RMS "
         f"mismatch {100 * check.rms_error:.1f} % of the step, largest "
         f"{100 * check.max_error:.1f} % (first milliseconds), final ratio "
         f"{check.final_ratio:.4f}.\n\n" + _images(fig_smith)),
    ]


def _bites_finding(d: dict) -> str:
    """The findings' sentence on where the delay bites, from the Smith study's results."""
    if "ki_limit_predicted" not in d:
        return ""
    text = (f" Fuzzy-PI's feedback barely passes through the delay; force-PI's does, and "
            f"loses stability above K_I = {d['ki_limit_predicted']:.3g} 1/s (predicted; "
            f"{d['ki_limit_simulated']:.3g} 1/s simulated), far above the paper's 1.2 1/s.")
    comp = d.get("compensators")
    if comp is not None:
        rows = {r["name"]: r for r in comp["rows"]}
        smith, bare = rows.get("Smith"), rows.get("none")
        if smith is not None and bare is not None and smith["settling_time_s"] is not None:
            verdict = ("does not settle" if bare["settling_time_s"] is None else
                       f"settles in {bare['settling_time_s']:.2f} s")
            text += (f" At K_I = {comp['ki']:.3g} 1/s, after a {comp['step']['amplitude_N']:g} "
                     f"N force step, the bare loop {verdict} and the Smith predictor settles "
                     f"in {smith['settling_time_s']:.2f} s.")
    return text


def _delay_bites(smith: SmithStudy) -> str:
    """The stability limit, the compensators and the paper-literal Fig. 14, where they ran."""
    parts = []
    lim = smith.limit
    if lim is not None:
        parts.append(
            "\n\nWhere the delay bites: force-PI's loop (measured force fed back) loses "
            f"stability at K_I = {lim.ki_limit_predicted:.3g} 1/s by the linear branch-6 loop, "
            f"{lim.ki_limit_simulated:.3g} 1/s in the robot "
            f"({100 * lim.relative_difference:+.1f} %; K_P = {lim.kp:g}, tau = {lim.delay:g} s):"
            "\n\n" + _table("delay_limit", "Force-PI's integral-gain sweep at the delay: the "
                             "linear loop's margins and the simulated verdict.", lim.table()))
    comp = smith.compensators
    if comp is not None:
        parts.append("\n\nThe compensators where the delay bites (docs/smith_predictor.md):"
                     "\n\n" + _table("compensators", "Force-PI above its stability limit "
                                      "through the delay, per compensator.", comp.table()))
    for trace in smith.paper_literal:
        d = trace.summary()
        closer = ("the feedback" if d["rms_feedback_minus_undelayed_N"]
                  < d["rms_plant_minus_undelayed_N"] else "the plant's force")
        caveat = ("" if passes_through_delay(trace.result.settings) else
                  " (this controller feeds back the T–S estimate on the pose, so its y_fb is "
                  "no force of the plant)")
        parts.append(
            f"\n\nEq. (47) read literally, {d['controller']}: the PI's predictor-augmented "
            f"feedback y_fb differs from the undelayed run's F6 by "
            f"{d['rms_feedback_minus_undelayed_N']:.3g} N RMS, the plant's delayed force by "
            f"{d['rms_plant_minus_undelayed_N']:.3g} N; {closer} is the closer to \"the same "
            f"as Fig. 10b\"{caveat}.")
    return "".join(parts)


def _workspace_section(rep: Reproduction, out: Path) -> tuple[str, str]:
    """Workspace, conditioning and forces: ours beside the paper's literal layout."""
    ws = rep.workspace
    first, second = ws.sentences()
    g = ws.volume_cells
    return ("6. Workspace, conditioning and forces",
            f"{first} {second}\n\nConstant orientation (home tilt), {g}^3-cell grid, "
            f"{ws.slice_cells}^2-cell slices (coarse: `pusupu workspace` computes finer ones); "
            f"limits: rail stroke, reach margin, middle-branch stroke, cond(J_H) < "
            f"{rep.robot.params.geometry.max_condition:g}; forces at rest under gravity, "
            f"bounds ±{rep.robot.params.motor.force_bound:.0f} N. {ws.poses} poses in "
            f"{ws.wall_s:.2f} s ({ws.speed.get('classify_poses_per_s', 0.0):.0f} poses/s "
            f"classified, {ws.speed.get('dynamics_poses_per_s', 0.0):.0f} poses/s with the "
            f"force maps). Definitions and the design sweep: docs/workspace.md.\n\n"
            + _table("workspace", "Our layout's workspace beside the paper's literal layout "
                     "(under our limits, and relaxed).", ws.table())
            + "\n\n" + _images(drawn(out, WORKSPACE_FIGURES)))


def _fit_sentence(label: str, E: tuple[float, ...] | list[float]) -> str:
    """One column's common + internal arithmetic in words (docs/results.md explains it)."""
    f = parity_fit(E)
    internal = f.readings()["internal larger"]["internal_force_N"]
    return (f"{label}: odd branches {f.odd:.2f} N, even {f.even:.2f} N (spread inside the "
            f"groups {f.residual_rms:.2f} N RMS, {f.residual_max:.2f} N at most): the larger "
            f"part is {f.larger:.2f} N and the smaller at least {f.smaller:.2f} N, "
            f"{'of opposite' if f.opposite else 'of the same'} signs; either the internal "
            f"part is the larger (an internal force of {internal:.1f} N) or the common one.")


def _claim_section(rep: Reproduction, out: Path) -> tuple[str, str]:
    """Where the paper's claim holds: the error decomposition and the claim map's slice."""
    t1 = rep.controllers.table1
    claim = rep.claim
    axes = ", ".join(f"{k} in {list(v)}" for k, v in claim.axes.items())
    n_ok = sum(r.ok for r in claim.rows)
    return ("7. Where the paper's claim holds",
            "**The force error along the internal-force direction.** With branches 1-5 "
            "holding the pose, an error that changes no motion lies along n (the internal "
            "force); the rest changes the platform's generalised force. Each run's error "
            "e(t) = F_actual - F_theory splits sample by sample into (n^T e) n and the rest; "
            "per branch, the mean absolute value of each part [N]:\n\n"
            + _table("decomposition", "Each branch's E split into its part along n (the "
                     "internal force) and the rest [N].", t1.decomposition_table()) + "\n\n"
            "The paper prints only E per branch. Modelling each branch's error as a common "
            "part c (the same in all six) plus an internal part u with the sign of n, the "
            "odd/even means give the larger part exactly and a lower bound of the smaller "
            "(docs/results.md):\n\n"
            f"* paper {_fit_sentence('E_T (fuzzy-PI)', PAPER_TABLE1['E_T'])}\n"
            f"* paper {_fit_sentence('E_P (force-PI)', PAPER_TABLE1['E_P'])}\n"
            f"* ours {_fit_sentence('E_T', t1.E_T.tolist())}\n"
            f"* ours {_fit_sentence('E_P', t1.E_P.tolist())}\n\n"
            f"**The claim map's fixed slice.** Both controllers at each of "
            f"{len(claim.rows)} points ({axes}; every other setting the default; "
            f"{n_ok} completed) in {claim.wall_s:.1f} s, on the "
            f"{_PLANT_NAMES.get(claim.base.plant, claim.base.plant)} (Kane's terms in the "
            "pose, no closures to solve; on the full slice its conclusion is the Pinocchio "
            "plant's word for word, docs/report.md). The full map is "
            "`pusupu sweep examples/claim_map.toml` (docs/results.md). Computed from the "
            "points:\n\n" + "\n".join(f"* {c}" for c in claim.conclusion()) + "\n\n"
            + _images(drawn(out, CLAIM_FIGURES)) + "\n\n"
            + _table("claim_points", "Every point of the claim map's slice: its settings, "
                     "the branches fuzzy-PI wins, mean E_T and E_P.", claim.table()))


def _redundancy_section(rep: Reproduction, out: Path) -> tuple[str, str]:
    """Why redundant actuation needs force control: internal force against assembly errors."""
    red = rep.redundancy
    comp = red.compliance[0]
    late = {c: red.mean(c, comp, "internal_late") for c in red.controllers}
    big = 1e3 * red.sizes[-1]
    fit = red.fits[("position", comp)] if ("position", comp) in red.fits else None
    slope = "" if fit is None else (f" All-position control's peak internal force grows by "
                                    f"{1e-3 * fit.slope:.0f} N per mm of error (R^2 "
                                    f"{fit.r2:.3f} over {len(red.sizes)} sizes).")
    ratio = (late["position"][-1] / late["internal-force"][-1]
             if "position" in late and "internal-force" in late else float("nan"))
    return ("8. Why redundant actuation needs force control",
            "Six position servos on a five-degree-of-freedom mechanism fight when the real "
            "geometry differs from the nominal one their references come from. Each "
            "controller on plants with random assembly errors (every per-leg component "
            "uniform in +-size, seed " + ", ".join(str(s) for s in red.seeds) + "), the "
            f"drives saturating at {rep.robot.params.motor.peak_current:g} A, "
            f"{'compliant' if comp else 'rigid'} transmissions, {red.duration:g} s of the "
            f"trajectory. At {big:g} mm the internal force held at the end (the last tenth's "
            "mean |n^T F|) is "
            + ", ".join(f"{late[c][-1]:.1f} N ({c})" for c in red.controllers) + "."
            + slope + f" The internal-force PI along n holds {ratio:.0f}x less than plain "
            "all-position control; the paper's hybrid schemes, branch 6 force-controlled, "
            "keep it at their force loop's error. The full grid (more sizes and seeds, "
            "compliant screws): `pusupu redundancy`; discussion in docs/redundancy.md.\n\n"
            + _images(drawn(out, REDUNDANCY_FIGURES)) + "\n\n"
            + _table("redundancy", "Internal force n^T F (peak, held at the end, RMS) and peak "
                     "current per controller against the assembly-error size, with the peak's "
                     "linear fit.", red.table()))


def _in_loop_section(rep: Reproduction) -> tuple[str, str]:
    """Identified branch-6 models on a mismatched plant: Table 1's E against the plant's needs."""
    loop = rep.in_loop
    plant = loop.plant.to_dict(rep.robot)
    name, study = next(iter(loop.identified.items()))
    floor = loop.floors.get(name)
    mass = study.physics.estimates()["platform_mass"]
    log = study.logs[0]
    base, base_fb = loop.baseline(), loop.baseline("feedback")
    phys = loop.runs[name]["physics"]
    ff, fb = phys["feedforward"], phys["feedback"]
    data_fb = {m: loop.runs[name][m]["feedback"] for m in ("lpv", "ts", "affine")
               if m in loop.runs[name]}
    floor_text = ("" if floor is None else
                  f" On a held-out log (the validation path, other sensor seed) its mean "
                  f"RMSE is {floor.rmse.mean():.3f} N against a noise floor of "
                  f"{floor.floor.mean():.3f} N, {floor.ratio:.2f}x (goal: within 1.2x; "
                  f"{'met' if floor.ratio <= 1.2 else 'missed'}); with ideal sensors it is "
                  f"{floor.ideal_rmse.mean():.3f} N. The floor is the sensors' own part: the "
                  "same run logged by ideal sensors, both logs through the same filter and "
                  "projection, the model's residuals subtracted.")
    text = (
        f"The plant carries a {plant['tool_mass_kg']:.3f} kg tool at the platform origin "
        f"(platform {plant['platform_mass_kg']:.3f} kg, 10 % heavier than the model's) and "
        f"slider friction of {plant['friction_viscous_N_s_per_m']:g} N s/m and "
        f"{plant['friction_coulomb_N']:g} N; the controllers keep the nominal model. The "
        f"models of `pusupu identify --data` are fitted on a {log['samples']}-sample log of "
        f"that plant's closed loop"
        + ("" if loop.log_plant is None else
           f" (simulated on the {_PLANT_NAMES.get(loop.log_plant, loop.log_plant)})")
        + f" on the {name} path (`simulate --log`: encoders, currents, "
        f"load cells with bias and noise; Savitzky–Golay window {log['filter']['window']}, "
        f"order {log['filter']['order']}). The physics regressor finds a platform mass of "
        f"{mass.value:.3f} +- {mass.std_error:.3f} kg "
        f"({100 * (mass.value / plant['platform_mass_kg'] - 1):+.2f} %)." + floor_text
        + "\n\nEach model then drives branch 6 on the reference trajectory (the loop runs on "
        f"the {_PLANT_NAMES.get(loop.loop_plant, loop.loop_plant)}, with the same tool and "
        "friction): as force-PI's "
        "setpoint and feed-forward (the model's F6 along the desired path; the measured force "
        "closes the loop) or as fuzzy-PI's feedback on the measured pose (with the same model "
        "along the path as its setpoint, and the path's rates). **Which E:** Table 1's E is "
        "the mean |F - F*| of a branch over the run, F* the theoretical force the robot needs "
        "for the desired motion. On a mismatched plant the force it needs is its own: E_plant "
        "takes F* from Kane's regressor with the plant's true parameters; E_nominal is Table "
        "1's formula with the nominal model's F*, which the nominal feed-forward meets by "
        "construction, so it scores agreement with a model known to be wrong. Branch 6's "
        f"E_plant is the issue's branch-6 E ({_ref('in_loop')}):\n\n"
        + _table("in_loop", "Each branch-6 model in each role on the heavier plant: branch "
                 "6's E against the plant's own forces and against the nominal ones, the mean "
                 "E_plant of the six branches and the peak internal force n^T F.",
                 loop.table())
        + f"\n\nThe identified physics feed-forward brings branch 6's E_plant from "
        f"{base.E_plant[5]:.2f} N (nominal Kane) to {ff.E_plant[5]:.2f} N "
        f"({'lower: the goal is met' if ff.E_plant[5] < base.E_plant[5] else 'not lower'}), "
        f"the six branches' mean from {base.E_plant.mean():.2f} N to "
        f"{ff.E_plant.mean():.2f} N and the peak internal force from "
        f"{base.internal_peak:.1f} N to {ff.internal_peak:.1f} N; what is left of branch 6's "
        f"is force-PI's own tracking error ({ff.E6_setpoint:.2f} N against its setpoint). "
        f"Against the nominal forces its E6 is {ff.E_nominal[5]:.2f} N, the nominal run's "
        f"{base.E_nominal[5]:.2f} N. As the feedback the physics model gives "
        f"{fb.E_plant[5]:.2f} N (nominal Kane {base_fb.E_plant[5]:.2f} N; its first-order "
        f"evaluation about the path is within {fb.linearisation_error:.3f} N of the model)."
        + ("" if not data_fb else
           " The data-only models, fitted on one path's log (whose poses span four of the "
           "five directions, so the log does not fix their pose gradients off it), as the "
           "feedback: branch-6 E_plant "
           + ", ".join(f"{run.E_plant[5]:.2f} N ({LOOP_LABELS[m]})"
                       for m, run in data_fb.items())
           + ". `pusupu identify --in-loop` adds a log of the built-in excitation; "
           "docs/identification.md discusses both."))
    return ("9. Identified models in the loop", text)


def _mean(xs: list[float]) -> float:
    return float(sum(xs) / len(xs)) if xs else float("nan")


def _findings(rep: Reproduction, r: dict, titles: dict[int, str]) -> list[str]:
    """The report's findings, each with its reason and its numbers, all from this run.

    Args:
        rep: The reproduction (for the reference slider speed and the position gain).
        r: Its results dict.
        titles: The numbered sections' titles, by number (for the links to them).
    """
    def see(n: int) -> str:
        return f" ({_anchor(titles[n])})" if n in titles else ""

    t1 = r["controllers"]["table1"]
    gain = t1["signed_improvement"]
    better = sum(1 for x in gain if x > 0)
    paper = t1["paper"]
    dec = t1["decomposition"]
    it, ip = dec["internal_force_error_T_N"], dec["internal_force_error_P_N"]
    ours = f" (our {_ref('table1')})" if 3 in titles else ""
    if better < 6:
        table1 = (f"**The paper's Table 1 comes out reversed**{ours}: fuzzy-PI has the "
                  f"smaller force error in "
                  f"{better} of 6 branches (paper: all 6), mean improvement "
                  f"{100 * _mean(gain):+.0f} % (paper {_mean(paper['Q_P']):+.0f} %). The "
                  "reason: fuzzy-PI's feedback is the T–S model of the force at the *measured "
                  "pose*; with branches 1-5 holding the pose, that estimate follows the theory "
                  "whatever branch 6 delivers, so the loop barely corrects branch 6's own "
                  "error, which force-PI measures. The part of the error along n, which no pose "
                  f"error shows, says so: {it:.2f} N with fuzzy-PI, {ip:.2f} N with "
                  f"force-PI{see(7)}.")
    else:
        table1 = (f"**The paper's Table 1 holds here**{ours}: fuzzy-PI has the smaller "
                  f"force error in all "
                  f"6 branches, mean improvement {100 * _mean(gain):+.0f} % (paper "
                  f"{_mean(paper['Q_P']):+.0f} %){see(3)}.")
    ratios = [pe / e for key in ("E_T", "E_P") for pe, e in zip(paper[key], t1[key], strict=True)
              if e > 0]
    magnitude = (f"**The paper's errors are {min(ratios):.0f}-{max(ratios):.0f}x ours:** E_T "
                 f"{min(t1['E_T']):.2f}-{max(t1['E_T']):.2f} N and E_P "
                 f"{min(t1['E_P']):.2f}-{max(t1['E_P']):.2f} N here, "
                 f"{min(paper['E_T']):.1f}-{max(paper['E_T']):.1f} N and "
                 f"{min(paper['E_P']):.1f}-{max(paper['E_P']):.1f} N in the paper. Its plant "
                 "(an ADAMS model whose friction, compliance and solver it does not give) and "
                 "its trajectory are not ours, and its literal geometry is degenerate"
                 f"{see(6)}; the claim map shows how much slider friction alone adds{see(7)}.")
    conclusion = r["claim_map"]["conclusion"]
    claim = ("**Where the paper's claim holds:** " + " ".join(conclusion[:2])
             + (" A sensor bias misleads force-PI, which follows its sensor, and not fuzzy-PI, "
                "whose T–S model reads no sensor." if any("sensor_bias" in c
                                                         for c in conclusion[:2]) else "")
             + (f" See {_anchor(titles[7])}." if 7 in titles else ""))
    runs = r["controllers"]["runs"]
    pos = 1e3 * max(m["max_position_error_m"] for m in runs.values())
    fuzzy = rep.controllers.runs["fuzzy-pi"]
    speed = 1e3 * float(np.abs(np.gradient(fuzzy.slider_ref[:, :5], fuzzy.t, axis=0)).max())
    kp = rep.robot.params.controller.position_kp
    slider = (f"**Slider error {pos:.2f} mm** (paper: below 1.5 mm). Its cause is the P "
              "position loop, which follows a moving reference with an error of about "
              f"v / K_p: the reference's peak slider speed {speed:.1f} mm/s over K_p = "
              f"{kp:g} 1/s is {speed / kp:.2f} mm. The paper's trajectory, and so its speed, is "
              f"not given{see(3)}.")
    zero = r["delay"]["zero"]
    hold = r["delay"]["hold"]
    zpeak = {k: v["peak_internal_force_N"] for k, v in zero.items()}
    smith = next((k for k in zpeak if "Smith" in k), None)
    delayed = next((k for k in zpeak if k != "no delay" and "Smith" not in k), None)
    delay = (f"**Delay {rep.smith.delay:g} s:** with the delay line starting at zero, branch "
             f"6 gives no force for the first {rep.smith.delay:g} s and the other five take "
             f"its load: an internal-force peak of {zpeak.get(delayed, float('nan')):.0f} N, "
             f"and {zpeak.get(smith, float('nan')):.0f} N with the Smith predictor "
             f"(undelayed {zpeak.get('no delay', float('nan')):.0f} N). A dead time cannot be "
             "predicted away: unlike the paper's Fig. 14, the predictor leaves the start-up "
             "transient as it is. With the delay line holding the static command the peaks are "
             + ", ".join(f"{v['peak_internal_force_N']:.1f} N ({k})" for k, v in hold.items())
             + f"{see(4)}." + _bites_finding(r["delay"]))
    red = r["redundancy"]
    big = max(red["sizes_m"])
    late = {c: _mean([x["internal_late"] for x in red["runs"]
                      if x["controller"] == c and x["size"] == big])
            for c in red["controllers"]}
    force_ctl = (f"**Why redundant actuation needs force control:** with {1e3 * big:g} mm "
                 "random assembly errors, six position servos fight over the misfit and hold "
                 f"{late.get('position', float('nan')):.0f} N of internal force at the end; "
                 f"force-PI, whose branch 6 gives way to it, holds "
                 f"{late.get('force-pi', float('nan')):.1f} N "
                 f"({late.get('position', float('nan')) / late.get('force-pi', float('nan')):.0f}x "
                 f"less){see(8)}.")
    dyn = max(v["max_rel_force_error"] for v in r["dynamics"].values())
    ident = r["identification"]
    mean, test = ident["mean_rmse_N"], ident["rmse_N"]["ts"]["test"]
    checks = (f"**Checks:** Kane's method and the Pinocchio constrained reference agree to "
              f"{dyn:.1e} (relative){see(1)}; the T–S models' test RMSE is "
              f"{mean['ts']['test']:.2f} N mean over the branches, the affine fit's "
              f"{mean['affine']['test']:.2f} N, the static floor's "
              f"{mean['static']['test']:.2f} N; fuzzy-PI's feedback (branch 6) "
              f"{test[5]:.2f} N{see(2)}.")
    return [table1, magnitude, claim, slider, delay, force_ctl, checks]


def write_report(rep: Reproduction, out: str | Path | OutputFolder = "reproduction",
                 progress: Callable[[str], None] | None = None, *, force: bool = False,
                 calibration: str | Path | None = None,
                 early: StageFigures | None = None) -> dict:
    """Write the report of a reproduction.

    Args:
        rep: The reproduction.
        out: Output folder, or an :class:`~pusupu.io.OutputFolder` prepared before the run
            (so that a bad folder fails before the computation).
        progress: Called with a line of text at each stage start and end.
        force: Overwrite files in ``out`` that pusupu did not write (a path ``out`` only).
        calibration: A finished calibration's folder for the section "Which explanation
            survives" (:mod:`pusupu.report.calibration_section`), or ``None``.
        early: The figures and animation drawn while the reproduction computed (its
            ``on_stage`` hook, into ``out``'s folder); the report draws the rest.

    Returns:
        The results dict with its run manifest (also written to ``out/results.json``).

    Raises:
        OutputError: ``out`` is a file, unwritable, or holds files of the report's names that
            pusupu did not write (without ``force``).
        InputError: ``calibration`` holds no calibration result.
    """
    if calibration is not None:
        read_calibration(calibration)  # before anything is written
    folder = out if isinstance(out, OutputFolder) else OutputFolder(
        out, "reproduce", force=force, planned=REPORT_FILES)
    with folder:
        results = _write(rep, folder, progress, calibration, early)
    assert folder.manifest is not None
    return {**results, "manifest": folder.manifest.to_dict()}


def _write(rep: Reproduction, folder: OutputFolder, progress: Callable[[str], None] | None,
           calibration: str | Path | None, early: StageFigures | None) -> dict:
    out = folder.path
    say = progress or (lambda s: None)
    total = len(STAGES) + len(REPORT_STAGES)
    stage_s = dict(rep.stage_s)
    results = rep.to_dict()
    if early is not None and early.out != out:
        raise ValueError(f"early figures were drawn into {early.out}, the report is {out}")

    say(f"[{len(STAGES) + 1}/{total}] animation ...")
    t0 = time.perf_counter()
    # The figures not drawn yet are drawn on worker processes from here on, beside the
    # animation.
    with FigureJob(rep, out, skip=() if early is None else early.groups).start() as figures:
        if early is not None and early.animating:
            info, stage_s["animation"] = early.animation()  # its own wall time, in its process
        else:
            info = draw_animation(rep.robot, rep.controllers.runs["fuzzy-pi"], out, rep.quick,
                                  folder.run_id)
            stage_s["animation"] = time.perf_counter() - t0
        results["animation"] = {"file": Path(info.path).name, "size_bytes": info.size_bytes,
                                "frames": info.frames, "duration_s": info.duration_s}
        say(f"[{len(STAGES) + 1}/{total}] animation: {stage_s['animation']:.1f} s")
        return _write_rest(rep, folder, say, total, stage_s, results, figures, early, info,
                           calibration)


def _write_rest(rep: Reproduction, folder: OutputFolder, say: Callable[[str], None],
                total: int, stage_s: dict[str, float], results: dict, figures: FigureJob,
                early: StageFigures | None, info: ExportInfo,
                calibration: str | Path | None) -> dict:
    out = folder.path
    say(f"[{total}/{total}] report ...")
    t0 = time.perf_counter()
    rep.identification.models.save(out / "ts_models.npz")
    for c, run in rep.controllers.runs.items():
        run.save(out / f"{c}.npz")
    figures.wait()
    if early is not None:
        early.wait()
    sections = _sections(rep, out)
    sections.append(("5. Animation", f"Meshcat standalone animation of the fuzzy-PI run: "
                     f"[animation.html](animation.html) ({info.size_bytes / 1e6:.2f} MB, "
                     f"{info.frames} frames, {info.duration_s:.1f} s; the motion magnified "
                     f"{ANIMATION_MAGNIFY:g}x about the first pose, the force arrows true: "
                     f"each force's deviation from theory, or the total forces). Options: "
                     f"docs/viewer.md."))
    sections.append(_workspace_section(rep, out))
    sections.append(_claim_section(rep, out))
    sections.append(_redundancy_section(rep, out))
    sections.append(_in_loop_section(rep))
    sections.append(calibration_section(calibration, out))
    if rep.notices:
        sections.append(("Notices raised during the run",
                         "\n".join(f"* {n}" for n in rep.notices)))
    m = rep.machine
    head = (f"# pusupu: reproduction of the 6PUS-UPU paper\n\nGenerated "
            f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')} by `pusupu reproduce"
            f"{' --quick' if rep.quick else ''}` (run `{folder.run_id}`, the run id of "
            f"results.json); every number below was computed by this run. "
            f"Machine: {m['platform']}, {m['cpus']} CPUs, Python {m['python']}, Pinocchio "
            f"{m['pinocchio']}, NumPy {m['numpy']}. The 3-D animation of the fuzzy-PI run: "
            f"[animation.html](animation.html).\n")
    titles = {int(t.split(".")[0]): t for t, _ in sections if t[:1].isdigit()}
    findings = "\n".join(f"* {f}" for f in _findings(rep, results, titles))
    glossary = "\n".join(f"* **{name}**: {text}." for name, text in GLOSSARY)
    glossary = ("One name for each controller and each error, in every figure, table and "
                "sentence below:\n\n" + glossary)
    tail = ["Wall time per stage", "Paper values used for comparison"]
    toc = "\n".join(f"* [{t}](#{heading_slug(t)})"
                     for t in ["Glossary", *(t for t, _ in sections), *tail])
    parts = [head, f"## Findings\n\n{findings}\n", f"## Contents\n\n{toc}\n",
             f"## Glossary\n\n{glossary}\n"]
    parts += [f"## {t}\n\n{b}\n" for t, b in sections]
    written = write_docs(out)
    # The report stage's own time up to this table (its HTML page is rendered after it).
    stage_s["report"] = time.perf_counter() - t0
    stage_rows = "\n".join(f"| {k} | {v:.1f} |" for k, v in stage_s.items())
    if early is None:
        caption = ("Wall time of each stage of this run, one after the other (the figures are "
                   "drawn on worker processes from the start of the animation stage, beside "
                   "it; the report stage up to writing this table, results.json has its "
                   "whole time).")
        last = f"| all stages | {sum(stage_s.values()):.1f} |"
    else:
        caption = ("Wall time of each stage of this run. The computing stages ran one after "
                   "the other; the animation and the figures were drawn on forked processes "
                   "beside them, each from the end of the stage whose study it shows (the "
                   "animation's row is its own process's time), so the rows add up to more "
                   "than the run's end-to-end time, the last row; the report stage up to "
                   "writing this table, results.json has its whole time.")
        last = f"| end to end | {time.perf_counter() - early.t0:.1f} |"
    parts.append("## Wall time per stage\n\n"
                 + _table("stages", caption,
                          f"| stage | wall [s] |\n|---|---|\n{stage_rows}\n{last}") + "\n")
    parts.append("## Paper values used for comparison\n\nTable 1: E_T "
                 f"{list(PAPER_TABLE1['E_T'])} N, E_P {list(PAPER_TABLE1['E_P'])} N, Q_P "
                 f"{list(PAPER_TABLE1['Q_P'])} %.\n")
    md = _number(link_docs("\n".join(parts)) if written else "\n".join(parts))
    (out / "report.md").write_text(md, encoding="utf-8")
    (out / "index.html").write_text(report_html(md, out), encoding="utf-8")
    stage_s["report"] = time.perf_counter() - t0
    results["stage_wall_s"] = stage_s
    # End to end: the stages' sum when they ran one after the other, else the elapsed time.
    results["total_wall_s"] = (sum(stage_s.values()) if early is None
                               else time.perf_counter() - early.t0)
    results["stages_overlap"] = early is not None
    folder.publish(results, robot_fingerprint(rep.robot))
    final = folder.final
    say(f"done in {results['total_wall_s']:.1f} s: {final / 'report.md'}, "
        f"{final / 'index.html'}")
    return results
