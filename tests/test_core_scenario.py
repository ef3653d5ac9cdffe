"""The compiled core's typed input: the C++ reads exactly CoreScenario's and CorePlant's fields.

``src/core`` reads its input only through the helpers of ``input.hpp`` (``scalar``, ``array``,
``object``), whose first argument is ``sc`` (a CoreScenario) or ``plant`` (a CorePlant); the
names read are parsed from the sources here, so a field renamed on either side fails this test
rather than a run.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from pusupu.dynamics import PinocchioModel
from pusupu.errors import InputError
from pusupu.simulation import SimulationSettings, build_scenario
from pusupu.simulation.core_scenario import (
    PLANT_KINDS,
    CorePlant,
    CoreScenario,
    core_plant,
    core_scenario,
)
from pusupu.simulation.engines import core

CORE_SRC = Path(__file__).resolve().parents[1] / "src" / "core"
#: A read through input.hpp: helper, optional template argument, (handle, "name".
READ = re.compile(r"\b(?:scalar|array|object)\s*(?:<[^;()]*?>)?\s*\(\s*(\w+)\s*,\s*\"(\w+)\"")
#: The input each handle name stands for.
HANDLES = {"sc": CoreScenario, "plant": CorePlant}
#: Every optional block on (Smith, delay, friction, speed and inertia feed-forward, preview,
#: T–S tables) and the plain force-PI without them.
SETTINGS = {
    "everything on": dict(controller="fuzzy-pi", delay=0.1, smith=True, delay_preview=True,
                          friction_coulomb=10.0, speed_feedforward=True,
                          inertia_feedforward=True),
    "force-pi": dict(controller="force-pi"),
    "internal-force, saturation, compliance, wrench": dict(
        controller="internal-force", saturation=True, compliance=True,
        wrench=(1.0, 0.0, -5.0, 0.0, 0.1, 0.0), assembly_error=(0.3e-3, 1)),
}


def _reads() -> dict[type, set[str]]:
    """The field names the C++ sources read, per input dataclass."""
    reads: dict[type, set[str]] = {cls: set() for cls in HANDLES.values()}
    for path in sorted(CORE_SRC.glob("*.[ch]pp")):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"\b(?:sc|plant)\.attr\(", text), f"{path.name} bypasses input.hpp"
        for handle, name in READ.findall(text):
            assert handle in HANDLES, f"{path.name} reads {name!r} from {handle!r}"
            reads[HANDLES[handle]].add(name)
    return reads


@pytest.mark.parametrize("cls", list(HANDLES.values()), ids=lambda c: c.__name__)
def test_cpp_reads_exactly_the_fields(cls):
    """Every field of the dataclass is read by the C++, and the C++ reads no other name."""
    fields = {f.name for f in dataclasses.fields(cls)}
    read = _reads()[cls]
    assert read == fields, (f"read, not a field: {sorted(read - fields)}; "
                            f"field, not read: {sorted(fields - read)}")


@pytest.fixture(scope="module", params=list(SETTINGS))
def built(request, robot):
    sc = build_scenario(robot, SimulationSettings(duration=0.2, **SETTINGS[request.param]))
    return sc, core_scenario(sc)


def _arrays(obj) -> dict[str, np.ndarray]:
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
            if isinstance(getattr(obj, f.name), np.ndarray)}


def test_arrays_are_frozen_float64_or_int64(built):
    """Every array handed to the C++ is float64 or int64, C-contiguous and read-only."""
    _, cs = built
    arrays = {**_arrays(cs), **{f"plant.{k}": a for k, a in _arrays(cs.plant).items()}}
    bad = {k: (a.dtype, a.flags.c_contiguous, a.flags.writeable) for k, a in arrays.items()
           if a.dtype not in (np.float64, np.int64) or not a.flags.c_contiguous
           or a.flags.writeable}
    assert not bad, bad


def test_optional_blocks_match_the_scenario(built):
    """The has_* flags and the optional signals say what the scenario holds."""
    sc, cs = built
    b6 = sc.branch6
    assert cs.has_smith == (b6.smith is not None) and cs.smith_a.shape[0] == cs.smith_b.size
    assert cs.has_delay == (b6.delay is not None)
    assert cs.has_friction == (sc.plant.friction is not None)
    assert cs.has_tables == (b6.tables is not None) and cs.ts_n_inputs == (5 * cs.has_tables)
    assert (cs.speed_ref is None) == (sc.speed_ref is None)
    assert (cs.f6_feedforward is None) == (b6.feedforward is None)
    assert cs.feedback_fn is None  # a T–S model is evaluated from its tables, force-PI has none
    assert cs.plant.kind in PLANT_KINDS and cs.plant.joint1_placement.shape == (6, 4, 4)
    m = sc.actuators
    assert cs.bank_position_branches == m.position_branches == cs.slider_ref.shape[1]
    assert cs.bank_speed_integral.size == m.position_branches
    assert cs.has_saturation == (m.current_limit is not None)
    assert cs.has_internal == (sc.internal is not None)
    assert cs.internal_direction.shape == ((sc.n_steps + 1, 6) if cs.has_internal else (0, 6))
    assert cs.has_transmission == (sc.transmission is not None)
    assert (cs.wrench is None) == (sc.wrench is None)
    # The plant's G: the drives' own, through compliant screws the sliders' G_s.
    want = (m.velocity_gain if sc.transmission is None
            else sc.transmission.slider_gain(m.velocity_gain))
    assert np.array_equal(cs.plant_damping, want)


def test_unknown_plant_kind_is_a_named_error(built):
    """A plant kind the core has no class for stops the run with its name, before any step."""
    _, cs = built
    other = dataclasses.replace(cs, plant=dataclasses.replace(cs.plant, kind="mujoco"))
    with pytest.raises(ValueError, match="unknown plant kind 'mujoco'"):
        core._core.run_closed_loop(other)


def test_wrong_dtype_is_a_named_error(built):
    """An array of another dtype is refused by field name, not silently converted."""
    _, cs = built
    other = dataclasses.replace(cs, slider_q=cs.slider_q.astype(np.float64))
    with pytest.raises(ValueError, match="slider_q: expected a C-contiguous int64 array"):
        core._core.run_closed_loop(other)


def test_core_plant_refuses_other_closures(robot):
    """A closure the core cannot rebuild (a CONTACT_6D) is an InputError naming it."""
    pm = PinocchioModel(robot)
    cm = pm.constraint_models[2]
    six = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, pm.model, cm.joint1_id,
                                   cm.joint1_placement, cm.joint2_id, cm.joint2_placement,
                                   pin.ReferenceFrame.LOCAL)
    six.name = "leg 3"
    pm.constraint_models[2] = six
    with pytest.raises(InputError, match="closure 'leg 3'.*CONTACT_3D closures in the LOCAL"):
        core_plant(pm)
