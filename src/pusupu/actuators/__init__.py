"""PMSM actuators and the fused servo/actuator bank of the six branches (paper Table 2, Sect. 4)."""

from .bank import ActuatorBank, BankMatrices, BankState
from .force_sensor import ForceSensor, SensorSpec
from .pmsm import (
    ActuatorOutput,
    ImplicitForce,
    PMSMActuator,
    ZOHBlock,
    as_vector,
    check_step,
    electrical_state_space,
    screw_force,
    zoh_block,
)
from .protocol import TwoStageStep
from .transmission import Transmission, TransmissionSpec

__all__ = [
    "ActuatorBank",
    "ActuatorOutput",
    "BankMatrices",
    "BankState",
    "ForceSensor",
    "ImplicitForce",
    "PMSMActuator",
    "SensorSpec",
    "Transmission",
    "TransmissionSpec",
    "TwoStageStep",
    "ZOHBlock",
    "as_vector",
    "check_step",
    "electrical_state_space",
    "screw_force",
    "zoh_block",
]
