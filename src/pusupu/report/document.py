"""Write a :class:`~pusupu.studies.reproduction.Reproduction` as a report.

Files in the output folder: ``report.md`` and ``index.html`` (the same report, figures inlined),
``results.json`` (every number, and the run manifest), the figure PNGs, the T–S models, both
controllers' results and a standalone Meshcat animation of the fuzzy-PI run. Every number is the
run's own. The folder is written through :class:`pusupu.io.OutputFolder`: staged, then published
as a whole, so an interrupted run leaves the previous report as it was.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from ..description.urdf import robot_fingerprint
from ..io import OutputFolder
from ..simulation import PAPER_TABLE1, parity_fit
from ..studies.comparison import CONTROLLERS
from ..studies.reproduction import STAGES, Reproduction
from ..studies.smith import robustness_table
from ..visualization import export_html
from .figures import (
    CLAIM_FIGURES,
    COMPARISON_FIGURES,
    IDENTIFICATION_FIGURES,
    REDUNDANCY_FIGURES,
    SMITH_FIGURES,
    TRAJECTORY_FIGURES,
    WORKSPACE_FIGURES,
    caption,
    claim_figures,
    comparison_figures,
    identification_figures,
    redundancy_figures,
    smith_figures,
    trajectory_figures,
    workspace_figures,
)
from .render import link_docs, report_html

#: How to read Table 1's improvement columns (printed under it).
TABLE1_NOTE = ("Improvement = (E_P - E_T) / E_P: positive where the fuzzy-PI controller has the "
               "smaller error, negative where it is worse (-100 % = twice the force-PI error); "
               "the paper's is its Q_P (Eq. (48)), all positive.")
#: Motion magnification of the report's animation (the reference moves +-15 mm; the page's
#: legend and section 5 state it).
ANIMATION_MAGNIFY = 4.0
#: The stages the report adds to the reproduction's.
REPORT_STAGES = ("animation", "report")
#: Every file of a report folder (``results.json`` holds the run manifest).
REPORT_FILES = ("report.md", "index.html", "results.json", "animation.html", "ts_models.npz",
                *(f"{c}.npz" for c in CONTROLLERS), *TRAJECTORY_FIGURES, *IDENTIFICATION_FIGURES,
                *COMPARISON_FIGURES, *SMITH_FIGURES, *WORKSPACE_FIGURES, *CLAIM_FIGURES,
                *REDUNDANCY_FIGURES)


def _images(paths: list[Path]) -> str:
    """Each figure as an image with its caption on the next line (one paragraph: a figure)."""
    return "\n\n".join(f"![{p.stem}]({p.name})\n*{caption(p)}*" for p in paths)


def _sections(rep: Reproduction, out: Path) -> list[tuple[str, str]]:
    dyn = rep.dynamics
    ident = rep.identification
    cmp = rep.controllers
    smith = rep.smith
    rb = ident.models.rule_base
    ms = cmp.metrics
    fig_id = identification_figures(ident, out)
    fig_cmp = comparison_figures(cmp, out)
    fig_smith = smith_figures(smith, out)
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
         "seeded random states around home:\n\n" + dyn.table() + "\n\n" + mujoco_text
         + "\n\n" + _images(trajectory_figures(ident, out))),
        ("2. T–S fuzzy identification (Fig. 9)",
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
         "error per branch [N]:\n\n"
         f"{ident.table()}\n\n"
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
        ("3. Force/position hybrid control (Figs. 10–12, Table 1)",
         f"Both controllers on the Pinocchio plant, 1 ms linearly implicit steps, "
         f"{cmp.runs['fuzzy-pi'].t[-1]:.1f} s. Our Table 1 beside the paper's:\n\n"
         f"{cmp.table1.table()}\n\n{TABLE1_NOTE} In our simulation the fuzzy-PI "
         f"controller has the smaller "
         f"force error in {cmp.fuzzy_better} of 6 branches; the paper reports fuzzy-PI better "
         f"in all six (Q_P 40–72 %). Max slider error of branches 1–5: "
         f"{1e3 * ms['fuzzy-pi'].max_position_error:.3f} mm (fuzzy-PI), "
         f"{1e3 * ms['force-pi'].max_position_error:.3f} mm (force-PI); paper Fig. 12b: "
         f"below 1.5 mm. Discussion in docs/results.md.\n\n" + _images(fig_cmp)),
        ("4. Delay and Smith predictor (Figs. 13–14)",
         "Transport delay tau = 0.2 s in the branch-6 command (Fig. 8a), fuzzy-PI controller. "
         "Delay line holding the static command before t = 0 (the robot was at rest):\n\n"
         f"{hold.table()}\n\nSame with the delay line starting at zero (Simulink's default, no "
         f"branch-6 force for the first 0.2 s):\n\n{zero.table()}\n\n"
         "Robustness of the predictor to its model's delay and gain:\n\n"
         f"{robustness_table(smith.robustness)}\n\nThe predictor's branch-6 model (derived from "
         f"the actuator parameters) against a simulated 20 N step of the whole robot: RMS "
         f"mismatch {100 * check.rms_error:.1f} % of the step, largest "
         f"{100 * check.max_error:.1f} % (first milliseconds), final ratio "
         f"{check.final_ratio:.4f}.\n\n" + _images(fig_smith)),
    ]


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
            + ws.table() + "\n\n" + _images(workspace_figures(ws, out)))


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
            f"{t1.decomposition_table()}\n\n"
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
            f"{n_ok} completed) in {claim.wall_s:.1f} s. The full map is "
            "`pusupu sweep examples/claim_map.toml` (docs/results.md). Computed from the "
            "points:\n\n" + "\n".join(f"* {c}" for c in claim.conclusion()) + "\n\n"
            + _images(claim_figures(claim, out)) + "\n\n" + claim.table())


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
            + _images(redundancy_figures(red, out)) + "\n\n" + red.table())


def _summary(r: dict) -> str:
    """Findings at a glance, every number from this run's results."""
    dyn = max(v["max_rel_force_error"] for v in r["dynamics"].values())
    t1 = r["controllers"]["table1"]
    better = sum(1 for x in t1["signed_improvement"] if x > 0)
    runs = r["controllers"]["runs"]
    pos = 1e3 * max(m["max_position_error_m"] for m in runs.values())
    hold, zero = r["delay"]["hold"], r["delay"]["zero"]
    peak = {k: v["peak_internal_force_N"] for k, v in hold.items()}
    zpeak = [v["peak_internal_force_N"] for v in zero.values()]
    ident = r["identification"]
    mean, test = ident["mean_rmse_N"], ident["rmse_N"]["ts"]["test"]
    red = r["redundancy"]
    big = max(red["sizes_m"])
    late = {c: [x["internal_late"] for x in red["runs"] if x["controller"] == c
                and x["size"] == big] for c in red["controllers"]}
    late_mean = {c: sum(v) / len(v) for c, v in late.items() if v}
    return "\n".join([
        f"* Kane's method and the Pinocchio constrained reference agree to {dyn:.1e} (relative) "
        f"on both trajectories and on random states.",
        f"* T–S identification (partition {tuple(ident['partitions'])}): test RMSE "
        f"{mean['ts']['test']:.2f} N mean over the branches "
        f"({min(test):.2f}-{max(test):.2f} N), affine least squares "
        f"{mean['affine']['test']:.2f} N, Kane static floor {mean['static']['test']:.2f} N "
        f"(T–S gain over affine {100 * ident['test_gain_over_affine']:.1f} %). The fuzzy-PI "
        f"feedback is its branch 6: test RMSE {test[5]:.2f} N, "
        f"{ident['reference_path_rmse_N']['ts'][5]:.2f} N on the reference path.",
        f"* Table 1: the fuzzy-PI controller is better than the force-feedback PI in {better} of "
        f"6 branches (paper: all 6). E_T {min(t1['E_T']):.2f}-{max(t1['E_T']):.2f} N, E_P "
        f"{min(t1['E_P']):.2f}-{max(t1['E_P']):.2f} N (paper: 12.7-24.8 and 41.8-46.5 N).",
        f"* Slider position error {pos:.2f} mm (paper: below 1.5 mm).",
        f"* Delay 0.2 s, delay line starting at zero: start-up internal force "
        f"{zpeak[1]:.0f} N without and {zpeak[2]:.0f} N with the Smith predictor (undelayed "
        f"{zpeak[0]:.0f} N).",
        "* Delay line holding the static command: internal-force peak "
        + ", ".join(f"{peak[k]:.1f} N ({k})" for k in hold) + ".",
        f"* Why force control: with {1e3 * big:g} mm assembly errors in the plant, all six "
        f"sliders position-servoed hold {late_mean.get('position', float('nan')):.0f} N of "
        f"internal force at the end, the hybrid force-PI "
        f"{late_mean.get('force-pi', float('nan')):.1f} N (section 8)."])


def write_report(rep: Reproduction, out: str | Path | OutputFolder = "reproduction",
                 progress: Callable[[str], None] | None = None, *, force: bool = False) -> dict:
    """Write the report of a reproduction.

    Args:
        rep: The reproduction.
        out: Output folder, or an :class:`~pusupu.io.OutputFolder` prepared before the run
            (so that a bad folder fails before the computation).
        progress: Called with a line of text at each stage start and end.
        force: Overwrite files in ``out`` that pusupu did not write (a path ``out`` only).

    Returns:
        The results dict with its run manifest (also written to ``out/results.json``).

    Raises:
        OutputError: ``out`` is a file, unwritable, or holds files of the report's names that
            pusupu did not write (without ``force``).
    """
    folder = out if isinstance(out, OutputFolder) else OutputFolder(
        out, "reproduce", force=force, planned=REPORT_FILES)
    with folder:
        results = _write(rep, folder, progress)
    assert folder.manifest is not None
    return {**results, "manifest": folder.manifest.to_dict()}


def _write(rep: Reproduction, folder: OutputFolder,
           progress: Callable[[str], None] | None) -> dict:
    out = folder.path
    say = progress or (lambda s: None)
    total = len(STAGES) + len(REPORT_STAGES)
    stage_s = dict(rep.stage_s)
    results = rep.to_dict()

    say(f"[{len(STAGES) + 1}/{total}] animation ...")
    t0 = time.perf_counter()
    fuzzy = rep.controllers.runs["fuzzy-pi"]
    info = export_html(rep.robot, fuzzy.t, fuzzy.pose_actual, fuzzy.forces_actual,
                       fuzzy.forces_theory, fps=15.0 if rep.quick else 30.0,
                       path=out / "animation.html", magnify=ANIMATION_MAGNIFY)
    results["animation"] = {"file": Path(info.path).name, "size_bytes": info.size_bytes,
                            "frames": info.frames, "duration_s": info.duration_s}
    stage_s["animation"] = time.perf_counter() - t0
    say(f"[{len(STAGES) + 1}/{total}] animation: {stage_s['animation']:.1f} s")

    say(f"[{total}/{total}] report ...")
    t0 = time.perf_counter()
    rep.identification.models.save(out / "ts_models.npz")
    for c, run in rep.controllers.runs.items():
        run.save(out / f"{c}.npz")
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
    if rep.notices:
        sections.append(("Notices raised during the run",
                         "\n".join(f"* {n}" for n in rep.notices)))
    stage_s["report"] = 0.0
    m = rep.machine
    stage_rows = "\n".join(f"| {k} | {v:.1f} |" for k, v in stage_s.items() if k != "report")
    head = (f"# pusupu: reproduction of the 6PUS-UPU paper\n\nGenerated "
            f"{time.strftime('%Y-%m-%d %H:%M:%S %Z')} by `pusupu reproduce"
            f"{' --quick' if rep.quick else ''}` (run `{folder.run_id}`, the run id of "
            f"results.json); every number below was computed by this run. "
            f"Machine: {m['platform']}, {m['cpus']} CPUs, Python {m['python']}, Pinocchio "
            f"{m['pinocchio']}, NumPy {m['numpy']}.\n")
    parts = [head, f"## Summary\n\n{_summary(results)}\n"]
    parts += [f"## {t}\n\n{b}\n" for t, b in sections]
    total_s = sum(v for k, v in stage_s.items() if k != "report")
    parts.append(f"## Wall time per stage\n\n| stage | wall [s] |\n|---|---|\n{stage_rows}\n"
                 f"| all stages | {total_s:.1f} |\n")
    parts.append("## Paper values used for comparison\n\nTable 1: E_T "
                 f"{list(PAPER_TABLE1['E_T'])} N, E_P {list(PAPER_TABLE1['E_P'])} N, Q_P "
                 f"{list(PAPER_TABLE1['Q_P'])} %.\n")
    md = link_docs("\n".join(parts), folder.final)
    (out / "report.md").write_text(md, encoding="utf-8")
    (out / "index.html").write_text(report_html(md, out), encoding="utf-8")
    stage_s["report"] = time.perf_counter() - t0
    results["stage_wall_s"] = stage_s
    results["total_wall_s"] = sum(stage_s.values())
    folder.publish(results, robot_fingerprint(rep.robot))
    final = folder.final
    say(f"done in {results['total_wall_s']:.1f} s: {final / 'report.md'}, "
        f"{final / 'index.html'}")
    return results
