"""The servo axis's continuous closed loop built block by block with python-control.

An implementation independent of :func:`pusupu.controllers.servo.closed_loop_state_space`
(transfer functions of paper Tables 2 and 4 joined by signal name), shared by the servo tests.
"""

import control as ct


def interconnected_loop(motor, gains, mass: float, speed_feedforward: bool = False,
                        inputs: tuple[str, ...] = ("s_ref", "F_ext")) -> ct.InputOutputSystem:
    """Closed loop of one axis on a rigid ``mass`` [kg]; outputs ``(s [m], i [A])``.

    Inputs by name among ``s_ref`` [m], ``v_ref`` [m/s] (fed forward as ``r v_ref`` only when
    ``speed_feedforward``) and ``F_ext`` [N].
    """
    r, g, m = motor.screw_ratio, gains, motor
    ff = 1.0 if speed_feedforward else 0.0
    # the feed-forward path exists only when v_ref is an input (python-control warns of an
    # unconnected one)
    speed_ref = ["w_p", "w_f"] if "v_ref" in inputs else ["w_p"]
    blocks = [
        ct.summing_junction(inputs=["s_ref", "-s"], output="e_s"),
        ct.tf([g.position_kp * r], [1], inputs="e_s", outputs="w_p"),
        ct.summing_junction(inputs=[*speed_ref, "-w"], output="e_w"),
        ct.tf([g.speed_kv * g.speed_tv, g.speed_kv], [g.speed_tv, 0], inputs="e_w",
              outputs="i_ref"),
        ct.summing_junction(inputs=["i_ref", "-i"], output="e_i"),
        ct.tf([g.current_ki * g.current_ti, g.current_ki], [g.current_ti, 0], inputs="e_i",
              outputs="v_cmd"),
        ct.tf([m.inverter_gain], [m.inverter_time_constant, 1], inputs="v_cmd", outputs="u"),
        ct.tf([m.torque_constant], [1], inputs="w", outputs="emf"),
        ct.summing_junction(inputs=["u", "-emf"], output="u_net"),
        ct.tf([1], [m.inductance, m.resistance], inputs="u_net", outputs="i"),
        ct.tf([m.force_per_amp], [1], inputs="i", outputs="F_em"),
        ct.summing_junction(inputs=["F_em", "F_ext"], output="F"),
        ct.tf([1], [mass, 0], inputs="F", outputs="v"),
        ct.tf([1], [1, 0], inputs="v", outputs="s"),
        ct.tf([r], [1], inputs="v", outputs="w"),
    ]
    if "v_ref" in inputs:
        blocks.append(ct.tf([ff * r], [1], inputs="v_ref", outputs="w_f"))
    return ct.interconnect(blocks, inplist=list(inputs), outlist=["s", "i"])
