"""Named option domains, declared once and read by the settings, the controllers and the CLI.

A leaf module (no heavy imports), so that ``pusupu --help`` can build every choice list without
importing the dynamics stack.
"""

from __future__ import annotations

#: Controllers. The paper's hybrid schemes (branches 1-5 position-servoed, branch 6 force-
#: controlled): T–S model on the measured pose in the feedback (the paper's proposal), the
#: measured branch-6 force in the feedback (the paper's "traditional PI"), no PI. And the
#: all-position schemes of redundant actuation: all six sliders position-servoed from the
#: nominal inverse kinematics (the baseline that fights a geometric misfit), and the same plus
#: a PI on the internal force along n applied only along n (the literature's remedy).
CONTROLLERS = ("fuzzy-pi", "force-pi", "feedforward", "position", "internal-force")

#: The controllers that position-servo all six sliders (no branch-6 force law).
ALL_POSITION_CONTROLLERS = ("position", "internal-force")

#: Desired trajectories of a closed-loop run (a TOML or CSV file of the user's is accepted too:
#: :data:`TRAJECTORY_FILE_PATTERN`).
TRAJECTORIES = ("reference", "validation", "hold", "excitation")

#: A trajectory file's name (``pusupu.description.trajectory_file``): timed poses or waypoints.
TRAJECTORY_FILE_PATTERN = r".+\.(toml|csv|TOML|CSV)"

#: Readings of the paper's Fig. 4 for the fuzzy-PI controller: the T–S model of F6 on the
#: measured pose as the PI's *feedback* against the planned F6* (the literal diagram), or as
#: the PI's *reference*, the measured branch-6 force being fed back.
READINGS = ("model-feedback", "model-reference")

#: What the branch-6 delay line outputs before its first command arrives.
DELAY_INITIAL = ("hold", "zero")

#: Where the branch-6 transport delay sits: in the command (to the actuator) or in the
#: measurement (the PI's feedback).
DELAY_CHANNELS = ("command", "measurement")

#: Where the branch-6 force PI enters: correcting the F6* feed-forward, or as the command.
FORCE_ENTRIES = ("feedforward", "current")

#: Closed-loop engines: the compiled core and the Python reference.
ENGINES = ("core", "python")

#: Plants of the closed loop: Pinocchio's constrained dynamics (the reference, also built into
#: the compiled engine), the pose in minimal coordinates with Kane's terms (both engines) and
#: MuJoCo's soft closures (the Python engine only; ``mujoco`` extra).
PLANTS = ("pinocchio", "minimal", "mujoco")

#: Integrators of the minimal-coordinate plant: semi-implicit Euler with the servos' damping
#: implicit (the Pinocchio plant's scheme) and classical Runge-Kutta 4 under the step's held
#: slider-force law (``docs/simulation.md``, "The plant in minimal coordinates").
PLANT_INTEGRATORS = ("euler", "rk4")

#: Table formats of a sweep.
TABLE_FORMATS = ("parquet", "csv")

#: What one sweep point evaluates: a closed-loop simulation, a design's workspace, or both
#: Table 1 controllers on one scenario (the claim map, ``pusupu.studies.claim_map``).
SWEEP_EVALUATIONS = ("simulation", "workspace", "claim")

#: The viewer's force-arrow groups: each force's deviation from theory, or the total forces.
ARROW_MODES = ("deviation", "total")

#: The engine every study and :func:`pusupu.simulate` use unless told otherwise, for a plant the
#: compiled engine has (the Python engine for the others).
DEFAULT_ENGINE = "core"
