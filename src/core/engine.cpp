// The compiled closed-loop engine: one call runs a whole CoreScenario
// (pusupu.simulation.core_scenario).
//
// It is the Python reference engine (src/pusupu/simulation/engines/python.py) transcribed
// operation by operation, in the same order, on the same numbers: the blocks (actuator_bank.hpp,
// branch6.hpp and what it holds, internal_force.hpp, transmission.hpp, rule_tables.hpp,
// recorder.hpp) are the Python blocks' twins, the plant is the class of CorePlant.kind
// (plant.hpp; the Pinocchio constrained plant, the same libpinocchio constraintDynamics the
// `pin` wheel calls, and its platform-wrench Jacobian; or kane.cpp's minimal-coordinate plant).
// Where a comment says "python.py" it names the line this code mirrors.
//
// Units: SI throughout (m, rad, s, N, A); forces are slider forces [N], positive up.

#include "engine.hpp"

#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "actuator_bank.hpp"
#include "branch6.hpp"
#include "divergence.hpp"
#include "input.hpp"
#include "internal_force.hpp"
#include "middle_pose.hpp"
#include "plant.hpp"
#include "recorder.hpp"
#include "rule_tables.hpp"
#include "transmission.hpp"

namespace nb = nanobind;
using Eigen::VectorXd;
using namespace pusupu;

namespace {

/// np.abs(x).max() over 6 values (NaN when any is NaN, as numpy) and its first argmax.
double max_abs(const double x[6], int &arg) {
  double m = -1.0;
  arg = 0;
  for (int i = 0; i < 6; ++i) {
    const double a = std::abs(x[i]);
    if (std::isnan(a)) return arg = i, a;
    if (a > m) m = a, arg = i;
  }
  return m;
}

/// float(feedback_fn(pose)) of a Python feedback model, pose (5,) a fresh numpy array.
double call(const nb::object &feedback_fn, const VectorXd &q, const int64_t *mq) {
  auto *pose = new double[5];
  middle_pose(q, mq, pose);
  nb::capsule owner(pose, [](void *p) noexcept { delete[] static_cast<double *>(p); });
  return nb::cast<double>(
      nb::float_(feedback_fn(nb::ndarray<nb::numpy, double>(pose, {5}, owner))));
}

/// Runs the scenario; returns the recorded arrays, the T–S counts, the divergence (or None)
/// and the loop's own wall time [s] (python.py's `run`, step for step).
nb::dict run_closed_loop(nb::handle sc) {
  const double dt = scalar<double>(sc, "dt");
  const size_t n = scalar<size_t>(sc, "n_steps");
  const size_t every = scalar<size_t>(sc, "record_every");
  const size_t n1 = n + 1;
  const double max_force = scalar<double>(sc, "max_force_n");
  const double max_current = scalar<double>(sc, "max_current_a");
  const double max_closure = scalar<double>(sc, "max_closure_m");

  const std::unique_ptr<Plant> plant = make_plant(object(sc, "plant"));
  const int nq = plant->nq(), nv = plant->nv();
  const View<int64_t> sq_v = array<int64_t>(sc, "slider_q", 6),
                      sv_v = array<int64_t>(sc, "slider_v", 6),
                      mq_v = array<int64_t>(sc, "middle_q", 5);
  const int64_t *sq = sq_v.data(), *sv = sv_v.data(), *mq = mq_v.data();
  ActuatorBank act(sc);
  const int servoed = act.p;  // 6: all sliders servoed (position, internal-force), no branch 6
  const bool saturation = act.has_limit;
  const double rotor = scalar<double>(sc, "rotor_inertia");
  const double m_rot_dt = rotor / dt;
  const View<double> f_init = array<double>(sc, "initial_forces", 6);
  Branch6 ctl(sc, dt, f_init.data()[5]);
  std::unique_ptr<InternalForce> internal;
  if (scalar<bool>(sc, "has_internal")) internal = std::make_unique<InternalForce>(sc, dt, n1);
  // The G the plant was built with: the drives' velocity_gain, through springs the sliders' G_s.
  const View<double> plant_damping_v = array<double>(sc, "plant_damping", 6);
  const double *plant_damping = plant_damping_v.data();
  const bool has_wrench = !object(sc, "wrench").is_none();
  const View<double> wrench = has_wrench ? array<double>(sc, "wrench", 6 * n1) : View<double>();
  // Slider friction (pusupu.dynamics.SliderFriction): F_f(v) and dt s(v) on the armature.
  const bool has_friction = scalar<bool>(sc, "has_friction");
  const double fr_viscous = scalar<double>(sc, "friction_viscous");
  const double fr_coulomb = scalar<double>(sc, "friction_coulomb");
  const double fr_speed = scalar<double>(sc, "friction_speed");
  const SliderFriction friction{fr_viscous, fr_coulomb, fr_speed};
  const bool measure = scalar<bool>(sc, "sensor_read");
  // The slider armature without friction (rotor + the servos' dt G): Plant.armature.
  double base_armature[6] = {0, 0, 0, 0, 0, 0};
  if (has_friction || saturation) {
    const View<double> arm = array<double>(sc, "armature", size_t(nv));
    for (int i = 0; i < 6; ++i) base_armature[i] = arm.data()[sv[i]];
  }

  // Branch-6 signals per control instant, and the feedback source.
  const View<double> reference = array<double>(sc, "f6_reference", n1);
  const View<double> inertia = array<double>(sc, "f6_inertia", n1);
  const View<double> excitation = array<double>(sc, "f6_excitation", n1);
  const View<double> noise = array<double>(sc, "f6_noise", n1);
  const bool has_ff = !object(sc, "f6_feedforward").is_none();
  const bool has_speed = !object(sc, "speed_ref").is_none();
  const View<double> ff = has_ff ? array<double>(sc, "f6_feedforward", n1) : View<double>();
  const size_t P = size_t(servoed);
  const View<double> speed = has_speed ? array<double>(sc, "speed_ref", P * n1) : View<double>();
  const View<double> slider_ref = array<double>(sc, "slider_ref", P * n1);
  std::unique_ptr<RuleTables> tables;
  if (scalar<bool>(sc, "has_tables")) tables = std::make_unique<RuleTables>(sc);
  const nb::object feedback_fn = object(sc, "feedback_fn");
  const bool callback = !tables && !feedback_fn.is_none();
  std::vector<double> excess(tables ? tables->na : 0);

  // python.py: state at rest, the initial solve, the t = 0 record.
  VectorXd q = Eigen::Map<const VectorXd>(array<double>(sc, "q0", nq).data(), nq);
  VectorXd v = Eigen::Map<const VectorXd>(array<double>(sc, "v0", nv).data(), nv);
  VectorXd tau = VectorXd::Zero(nv);
  double F_screw[6], currents[6], F_em[6], f0[6], sl[6], vs[6], vs_new[6], pose[5];
  double extra[6], gain_s[6], u_new[6];
  for (int i = 0; i < 6; ++i) {
    F_screw[i] = f_init.data()[i];
    currents[i] = F_screw[i] / act.fpa;
  }
  // The branch-6 command, or the internal-force command along n when all six sliders are
  // servoed (none at rest: the servos hold the static forces).
  double cmd_plant = servoed == 5 ? F_screw[5] : 0.0;
  // Compliant transmissions: the motor sides start at rest, the springs holding the forces.
  std::unique_ptr<Transmission> tr;
  if (scalar<bool>(sc, "has_transmission")) {
    for (int i = 0; i < 6; ++i) sl[i] = q[sq[i]];
    tr = std::make_unique<Transmission>(sc, sl, F_screw);
  }
  // The Smith predictor's y_fb and y-hat per recording instant, when asked.
  const bool record_feedback = scalar<bool>(sc, "record_feedback");
  if (record_feedback && !ctl.smith)
    throw std::invalid_argument("record_feedback: the scenario has no Smith predictor");
  Recorder rec(scalar<size_t>(sc, "n_records"), record_feedback);
  plant->accelerations(q, v, tau);
  middle_pose(q, mq, pose);
  rec.add(0.0, pose, q, sq, F_screw, cmd_plant, currents, plant->closure_gap());

  std::unique_ptr<Stop> stop;
  size_t k = 0;
  const auto t0 = std::chrono::steady_clock::now();
  {
    // The GIL is only needed to call a Python feedback model (and on the error paths).
    std::unique_ptr<nb::gil_scoped_release> nogil;
    if (!callback) nogil = std::make_unique<nb::gil_scoped_release>();
    try {
      for (; k < n; ++k) {
        const size_t k1 = k + 1;
        for (int i = 0; i < 6; ++i) sl[i] = q[sq[i]], vs[i] = v[sv[i]];
        // What the drives' encoders read: the sliders, or the motor sides through a spring.
        const double *enc = tr ? tr->position : sl, *enc_rate = tr ? tr->rate : vs;
        if (servoed == 6) {  // all six sliders servoed; an internal-force PI along n or none
          if (internal) cmd_plant = internal->step(k, F_screw, extra);
          act.prepare(&slider_ref.data()[6 * k1], enc, 0.0,
                      has_speed ? &speed.data()[6 * k1] : nullptr, internal ? extra : nullptr,
                      f0);
        } else {  // python.py's _hybrid_forces
          // Branch 6: force controller (model and sensor read at the start of the step).
          double estimate = 0.0;
          const bool has_estimate = tables || callback;
          if (tables) {
            middle_pose(q, mq, pose);
            bool clamped, uncovered;
            estimate = tables->evaluate(pose, clamped, uncovered);
            if (clamped) {
              tables->excess(pose, excess.data());
              rec.clamped(excess);
            }
            if (uncovered) ++rec.uncovered_steps;
          } else if (callback) {
            estimate = call(feedback_fn, q, mq);
          }
          const double measured = measure ? ctl.sensor.read(F_screw[5], noise.data()[k]) : 0.0;
          // Branch6.law_inputs: (reference, feedback) of the reading.
          double ref = reference.data()[k1], fb = estimate;
          bool ref_numpy = true, fb_numpy = false;
          if (!has_estimate || ctl.model_reference)
            fb = measured, fb_numpy = ctl.sensor.reading_numpy();
          if (has_estimate && ctl.model_reference) ref = estimate, ref_numpy = false;
          // delay_channel "measurement": the feedback arrives late (a Python float then).
          if (ctl.feedback_line) fb = ctl.arrive(fb), fb_numpy = false;
          const double u = ctl.control(ref, fb, has_ff ? &ff.data()[k1] : nullptr, ref_numpy,
                                       fb_numpy);
          cmd_plant = ctl.command(u, inertia.data()[k1], excitation.data()[k1]);
          act.prepare(&slider_ref.data()[5 * k1], enc, cmd_plant,
                      has_speed ? &speed.data()[5 * k1] : nullptr, nullptr, f0);
        }
        // This step's G when it differs from the plant's own (a drive saturated), else null.
        const double *damping = nullptr;
        if (saturation) {  // the drives' limits at the start velocity (ActuatorBank.limit)
          act.limit(enc_rate, f0);
          if (act.any_saturated) {
            damping = act.step_gain;
            rec.saturated(double(k1) * dt, act.saturated);
          }
        }
        if (tr) {  // the springs turn the drives' force into the sliders'
          tr->prepare(f0, damping ? act.step_gain : act.velocity_gain, sl, f0, gain_s);
          if (damping) damping = gain_s;
        }
        // PinocchioPlant.step: tau = J_P^T w at the start positions, plus f0 - G v on the
        // sliders; a saturated step's armature rotor + dt G.
        if (has_wrench) plant->platform_wrench_torques(q, &wrench.data()[6 * k], tau);
        const double *G = damping ? damping : plant_damping;
        for (int i = 0; i < 6; ++i) {
          const double slider = f0[i] - G[i] * vs[i];
          tau[sv[i]] = has_wrench ? tau[sv[i]] + slider : slider;
        }
        if (has_friction)  // SliderFriction.force_and_slope: F_f(v) now, dt s(v) as armature
          for (int i = 0; i < 6; ++i) {
            const double t = std::tanh(vs[i] / fr_speed);
            tau[sv[i]] += -fr_viscous * vs[i] - fr_coulomb * t;
            const double base = damping ? rotor + dt * damping[i] : base_armature[i];
            plant->set_armature(
                int(sv[i]), base + dt * (fr_viscous + (fr_coulomb / fr_speed) * (1.0 - t * t)));
          }
        else if (saturation)  // a saturated step's rotor + dt G, else the plant's own again
          for (int i = 0; i < 6; ++i)
            plant->set_armature(int(sv[i]), damping ? rotor + dt * damping[i] : base_armature[i]);
        plant->hold(f0, G, has_friction ? &friction : nullptr);  // the minimal plant's RK4
        // PinocchioModel.advance: a = constraintDynamics(q, v, tau); v += dt a; q += dt v.
        plant->advance(q, v, tau, dt);
        for (int i = 0; i < 6; ++i) vs_new[i] = v[sv[i]];
        if (!tr) {
          act.commit(vs_new, F_em, currents);
          for (int i = 0; i < 6; ++i) F_screw[i] = F_em[i] - m_rot_dt * (vs_new[i] - vs[i]);
        } else {  // the motor sides' new rates drive the servos; the springs' force is the screw's
          tr->commit(vs_new, u_new, F_screw);
          act.commit(u_new, F_em, currents);
        }
        ctl.sensor.update(F_screw[5]);
        // The divergence checks, in python.py's order.
        int arg;
        const double fmax = max_abs(F_screw, arg);
        if (!std::isfinite(fmax)) throw Stop{"state", NAN, -1, ""};
        if (fmax > max_force) throw Stop{"force", fmax, arg, ""};
        const double imax = max_abs(currents, arg);
        if (imax > max_current) throw Stop{"current", imax, arg, ""};
        if (k1 % every == 0) {
          if (!q.allFinite()) throw Stop{"state", NAN, -1, ""};
          const double gap = plant->closure_gap();
          if (gap > max_closure) throw Stop{"closure_residual", gap, -1, ""};
          middle_pose(q, mq, pose);
          rec.add(double(k1) * dt, pose, q, sq, F_screw, cmd_plant, currents, gap);
        }
        // The PI's feedback y_fb formed in a step that starts at a recording instant.
        if (record_feedback && k % every == 0)
          rec.add_feedback(ctl.smith->feedback, ctl.smith->model_output);
      }
    } catch (Stop &s) {
      stop = std::make_unique<Stop>(std::move(s));
    } catch (nb::python_error &e) {  // the Python feedback model raised (GIL held)
      if (!e.matches(PyExc_Exception)) throw;  // KeyboardInterrupt, SystemExit: not ours
      stop = std::make_unique<Stop>(raised(
          nb::cast<std::string>(nb::borrow(e.type()).attr("__name__")) + ": " +
          nb::cast<std::string>(nb::str(e.value()))));
    } catch (std::exception &e) {  // anything else inside the loop: keep what was computed
      stop = std::make_unique<Stop>(raised(e.what()));
    }
  }
  const double loop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // python.py: a divergence is dated at the end of the failing step, (k + 1) dt.
  return rec.output(stop.get(), double(k + 1) * dt, loop_s);
}

}  // namespace

void bind_engine(nb::module_ &m) {
  m.def("run_closed_loop", &run_closed_loop, nb::arg("scenario"),
        "Run a pusupu.simulation.core_scenario.CoreScenario; returns a dict of recorded arrays "
        "and counts.");
}
